"""The exception tree of cram. Every error the native core reports arrives as one of these.

- :class:`CramError` — base of everything cram raises on purpose.
- :class:`ConfigError` — an invalid parameter, config or input value (also a ``ValueError``).
- :class:`CheckpointError` — a damaged, foreign or future-version file (also a ``ValueError``).
- :class:`CapacityError` — a network's memory is full (also a ``RuntimeError``).

Wrong array shapes and non-finite arrays raise plain ``ValueError`` naming the argument;
non-numeric input raises ``TypeError``; file-system failures raise ``OSError``.
"""

from __future__ import annotations


class CramError(Exception):
    """Base class of cram's errors."""


class ConfigError(CramError, ValueError):
    """A parameter, config field or input value is out of range; the message names it."""


class CheckpointError(CramError, ValueError):
    """A saved network or learner checkpoint is truncated, corrupted or of a newer format."""


class CapacityError(CramError, RuntimeError):
    """A network's memory reached its ``max_cells``."""


__all__ = ["CramError", "ConfigError", "CheckpointError", "CapacityError"]
