"""Experiments as plain data, and running them: one config → one learner → results.

An [`ExperimentConfig`][cram.ExperimentConfig] is a complete, validated config dict (arm, trajectory,
controller, trial settings, number of trials) that round-trips through TOML, so an
experiment is a file that reproduces it. [`run_experiments()`][cram.run_experiments] runs several in parallel
threads (each trial releases the GIL) with a progress bar per run.
"""

from __future__ import annotations

import threading
from collections.abc import Iterable, Sequence
from concurrent.futures import ThreadPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from pathlib import Path
from typing import Any

from . import _cram
from ._files import read_text, write_atomic
from .errors import ConfigError
from .learner import Learner
from .progress import Progress
from .results import Results

PAPER_SCHEMES: tuple[str, ...] = tuple(_cram.PAPER_SCHEMES)
"""The schemes of the paper's Table II, in plotting order (as the core lists them)."""
STUDY_SCHEMES: tuple[str, ...] = tuple(_cram.SCHEMES)
"""What ``cram reproduce`` runs by default: the paper's schemes, then ours (F: smooth torques), which the
figures and tables label as not the paper's."""
BASELINES = ("model_based", "motor_pd")
"""The baselines: model-based backstepping (a perfect model) and PD on the motors."""


class ExperimentConfig:
    """A complete experiment config: every default filled in and checked.

    Sections: `name`, `trials`, `arm`, `trajectory`, `controller`, `trial` (as `cram config E`
    prints them, every field commented). Immutable: `replace` makes a changed copy. It wraps
    the core's own config (checked without building any network), so a
    [`Learner`][cram.Learner] built from it crosses into Rust once, with no dict round-trip.

    Args:
        data: A config dict; missing sections and fields take the paper's values.

    Raises:
        ConfigError: An unknown or invalid field, naming it.
    """

    __slots__ = ("_native",)
    _native: _cram.ExperimentConfig

    def __init__(self, data: dict[str, Any] | _cram.ExperimentConfig | None = None):
        if not isinstance(data, _cram.ExperimentConfig):
            data = _cram.ExperimentConfig(dict(data or {}))
        object.__setattr__(self, "_native", data)

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("an ExperimentConfig is immutable: use replace(...)")

    @classmethod
    def preset(cls, name: str = "E", /, **overrides: Any) -> ExperimentConfig:
        """The paper's experiment with a preset controller, sections or fields replaced.

        Args:
            name: `"A"` … `"F"`, `"model_based"`, `"motor_pd"`, `"rigid_neuroadaptive"` or
                `"joint_pd"` (the former `"pd"`, `"rigid"`, `"rigid_pd"` still work and warn).
            **overrides: Sections, fields or dotted paths to replace, as `replace` takes them:
                `trials=10`, `controller={"beta": 0.5}`.

        Returns:
            The experiment config.

        Raises:
            ConfigError: An unknown preset, or an unknown or invalid field, naming it.
        """
        native = _cram.ExperimentConfig.preset(name)
        return cls(native.replace(**overrides) if overrides else native)

    @classmethod
    def paper(cls, preset: str = "E", /, **overrides: Any) -> ExperimentConfig:
        """The paper's experiment with a preset controller (the same as `preset`).

        Args:
            preset: `"A"` … `"F"`, `"model_based"`, `"motor_pd"`, `"rigid_neuroadaptive"` or
                `"joint_pd"` (the former `"pd"`, `"rigid"`, `"rigid_pd"` still work and warn).
            **overrides: Sections, fields or dotted paths to replace.

        Returns:
            The experiment config.

        Raises:
            ConfigError: An unknown preset, or an unknown or invalid field, naming it.
        """
        return cls.preset(preset, **overrides)

    @classmethod
    def from_toml(cls, source: str | Path) -> ExperimentConfig:
        """Read one experiment from a TOML file or TOML text.

        Args:
            source: A path, or the TOML text itself.

        Returns:
            The experiment config.

        Raises:
            ConfigError: Not exactly one experiment, or an invalid field (naming the line).
            OSError: The file cannot be read.
        """
        configs = load_configs(source)
        if len(configs) != 1:
            raise ConfigError(f"expected one experiment, found {len(configs)} [[experiment]] tables")
        return configs[0]

    @property
    def joints(self) -> int:
        """The number of joints of the arm (1 to 7), read from the per-joint arrays."""
        return self._native.joints

    def to_toml(self) -> str:
        return self._native.to_toml()

    def save(self, path: str | Path) -> None:
        """Write the TOML atomically (a crash leaves the old file or the new one).

        Args:
            path: The file to write.

        Raises:
            OSError: The file cannot be written.
        """
        write_atomic(path, self.to_toml().encode("utf-8"))

    def replace(self, **overrides: Any) -> ExperimentConfig:
        """A checked copy with sections or fields replaced.

        Args:
            **overrides: Sections, fields or dotted paths: `trials=10`,
                `controller={"beta": 0.5}` (a dict merges into the section unless it carries
                its own `kind`), `**{"controller.beta": 0.5, "trial.period": 2e-3}`.

        Returns:
            The new config.

        Raises:
            ConfigError: An unknown or invalid field, naming it.
        """
        return ExperimentConfig(self._native.replace(**overrides))

    def validate(self) -> None:
        """Check every section again, as building would, allocating no network.

        Raises:
            ConfigError: An invalid field, naming it.
        """
        self._native.validate()

    def to_dict(self) -> dict[str, Any]:
        return self._native.to_dict()

    @property
    def native(self) -> _cram.ExperimentConfig:
        """The core's config object."""
        return self._native

    @property
    def name(self) -> str:
        return self._native.name

    @property
    def trials(self) -> int:
        return self._native.trials

    @property
    def realizations(self) -> int:
        """How many realizations [`run_experiments()`][cram.run_experiments] runs (1: one run)."""
        return int(self.to_dict()["realizations"])

    def realization(self, k: int) -> ExperimentConfig:
        """The single run that is realization ``k`` of this experiment: its initial states
        perturbed with ``trial.realization.index = k`` (0: exact), the seed and size kept.

        Args:
            k: The realization's index, 0 or more.

        Returns:
            The config of that one run.

        Raises:
            ValueError: `k` not a non-negative integer.
        """
        if isinstance(k, bool) or not isinstance(k, int) or k < 0:
            raise ValueError(f"`k` must be a non-negative integer, got {k!r}")
        return self.replace(realizations=1, trial={"realization": {"index": k}})

    def learner(self) -> Learner:
        """A fresh learner for this experiment (one realization: ``trial.realization``)."""
        return Learner.from_config(self)

    def __getitem__(self, key: str) -> Any:
        return self.to_dict()[key]

    def __eq__(self, other: object) -> bool:
        return isinstance(other, ExperimentConfig) and other._native == self._native

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return repr(self._native)

    def __reduce__(self) -> tuple[Any, ...]:
        return (ExperimentConfig, (self.to_dict(),))


def load_configs(source: str | Path) -> list[ExperimentConfig]:
    """Read a TOML file (or TOML text) holding one experiment or `[[experiment]]` tables.

    Args:
        source: A path, or the TOML text itself.

    Returns:
        The experiments, in the file's order.

    Raises:
        ConfigError: An invalid file, naming the file, the line and the field.
        OSError: The file cannot be read.
    """
    path: Path | None = None
    if isinstance(source, Path) or (
        isinstance(source, str) and "\n" not in source and source.endswith(".toml")
    ):
        path = Path(source)
        text = read_text(path, "config file")
    else:
        text = str(source)
    # The core names the file in the message, with the line and the field (`.loc`, `.line`);
    # a URDF arm's file (`arm.urdf`) is relative to the config file's folder.
    natives = _cram.experiments_from_toml(text, path)
    return [ExperimentConfig(n) for n in natives]


def save_configs(configs: Sequence[ExperimentConfig], path: str | Path) -> None:
    """Write several experiments as `[[experiment]]` tables, atomically.

    Args:
        configs: The experiments.
        path: The file to write.

    Raises:
        OSError: The file cannot be written.
    """
    write_atomic(path, _cram.configs_to_toml([c.native for c in configs]).encode("utf-8"))


def paper_configs(
    schemes: Iterable[str] = STUDY_SCHEMES, baselines: bool = True, trials: int = 100
) -> list[ExperimentConfig]:
    """The experiments of `cram reproduce`: the paper's schemes, ours, and the baselines.

    Args:
        schemes: The schemes, `"A"` … `"F"` (all by default).
        baselines: Add model-based backstepping and PD.
        trials: Trials of each experiment.

    Returns:
        The experiment configs, in plotting order.

    Raises:
        ConfigError: An unknown scheme.
    """
    presets = [s.strip().upper() for s in schemes] + (list(BASELINES) if baselines else [])
    return [ExperimentConfig.paper(p, trials=trials) for p in presets]


def run_experiments(
    configs: Sequence[ExperimentConfig],
    *,
    jobs: int = 2,
    progress: bool | None = None,
    keep: Iterable[int] = (1, -1),
    stop: threading.Event | None = None,
) -> dict[str, Results]:
    """Run every experiment for its number of trials, ``jobs`` at a time in threads (each
    trial runs in Rust with the GIL released). Ctrl-C stops every run after its current
    trial; the finished trials are returned, marked ``interrupted``.

    An experiment with ``realizations = K > 1`` runs K times, realization k with
    ``trial.realization.index = k`` (0 is the single run's bits), all in the same pool; its
    result is realization 0's with every realization in `Results.realizations`, from which
    `Results.median` and `Results.band` are taken. Logs are kept for
    realization 0 only.

    Args:
        configs: The experiments (their names must be unique).
        jobs: Experiments run at once.
        progress: Show a progress bar per run (tqdm) on stderr: `None` (the default) on a
            terminal or in a notebook only, `True` anywhere, `False` never.
        keep: The trials whose logs to keep (1-based; negative counts from the last).
        stop: An event that stops every run after its current trial when set.

    Returns:
        Name → [`Results`][cram.Results], in the order of `configs`.

    Raises:
        ConfigError: Names that are not unique.
        ValueError: `jobs` < 1.
    """
    names = [c.name for c in configs]
    if len(set(names)) != len(names):
        raise ConfigError(f"experiment names must be unique, got {names}")
    if jobs < 1:
        raise ValueError(f"`jobs` must be >= 1, got {jobs}")
    stop = stop or threading.Event()
    # One job per realization, named apart on the progress bars.
    runs: dict[str, tuple[str, int, ExperimentConfig]] = {}
    for c in configs:
        k_total = c.realizations
        for k in range(k_total):
            label = c.name if k_total == 1 else f"{c.name} #{k}"
            runs[label] = (c.name, k, c if k_total == 1 else c.realization(k).replace(name=label))
    board = Progress({label: c.trials for label, (_, _, c) in runs.items()}, enabled=progress)
    keep = tuple(keep)

    def one(config: ExperimentConfig, k: int) -> Results:
        return config.learner().run(config.trials, progress=board, keep=keep if k == 0 else (), stop=stop)

    done: dict[str, Results] = {}
    pool = ThreadPoolExecutor(max_workers=jobs)
    try:
        futures = {label: pool.submit(one, c, k) for label, (_, k, c) in runs.items()}
        for label, future in futures.items():
            while True:
                try:
                    done[label] = future.result(timeout=0.1)
                    break
                except FutureTimeout:
                    continue
    except KeyboardInterrupt:
        stop.set()
        # Every running trial now stops within a fraction of a second; wait for them, and
        # keep every finished result however often Ctrl-C comes again meanwhile.
        for label, future in futures.items():
            while label not in done:
                try:
                    done[label] = future.result()
                    done[label].interrupted = True
                except KeyboardInterrupt:
                    continue
    finally:
        pool.shutdown(wait=True)
        board.close()
    results: dict[str, Results] = {}
    for c in configs:
        parts = [done[label] for label, (name, _, _) in runs.items() if name == c.name and label in done]
        if len(parts) != c.realizations:
            continue
        if c.realizations > 1:
            for r in parts:
                r.name = c.name
            first = parts[0]
            first.config = c.to_dict()
            first.realizations = parts
            first.interrupted = any(r.interrupted for r in parts)
        results[c.name] = parts[0]
    return {n: results[n] for n in names if n in results}


__all__ = [
    "ExperimentConfig",
    "load_configs",
    "save_configs",
    "paper_configs",
    "run_experiments",
    "PAPER_SCHEMES",
    "STUDY_SCHEMES",
    "BASELINES",
]
