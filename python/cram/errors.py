"""The exception tree of cram. Every error the native core reports arrives as one of these.

- [`CramError`][cram.CramError] — base of everything cram raises on purpose.
- [`ConfigError`][cram.ConfigError] — an invalid parameter, config or input value (also a ``ValueError``).
  Where the fault is one config field's, ``e.loc`` holds its keys from the top of the experiment
  config (``("controller", "beta")``, list indices as ints) and ``e.line`` its line in the TOML file
  it was read from (else ``None``); the message is built from them by the core.
- [`CheckpointError`][cram.CheckpointError] — a damaged, foreign or future-version file (also a
  ``ValueError``).
- [`CapacityError`][cram.CapacityError] — a network's memory is full (also a ``RuntimeError``).
- [`BusyError`][cram.BusyError] — a learner is running a trial in another thread (also a ``RuntimeError``).

Wrong array shapes and non-finite arrays raise plain ``ValueError`` naming the argument;
non-numeric input raises ``TypeError``; file-system failures raise ``OSError``.
"""

from __future__ import annotations

# The classes are the native module's own (its errors are raised as them); they live here.
from ._cram import BusyError, CapacityError, CheckpointError, ConfigError, CramError

__all__ = ["CramError", "ConfigError", "CheckpointError", "CapacityError", "BusyError"]
