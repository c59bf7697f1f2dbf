"""A sweep as plain data: a base experiment, axes over its fields by dotted path, and how the
axes combine into points.

A path names a field of the *normalised* experiment config (every default filled in, as
`cram._cram.normalize_config()` returns it), so any field the core knows can be swept
and nothing here lists them: ``controller.epsilon``, ``trial.period``, ``arm.tip_masses.1``
(a list element, counted from 0) or ``controller.networks.*.layers`` (``*``: every element of
a list or every entry of a table). Every path and every value is checked before anything
runs; an error names the axis and the field.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import sys
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Union

from .. import _cram
from .._files import read_text
from ..errors import ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python < 3.11 only
    import tomli as tomllib

#: How axes combine: every combination, or the i-th value of every axis together.
COMBINES = ("product", "zip")
#: Keys a sweep file may hold.
SWEEP_KEYS = ("name", "base", "preset", "trials", "combine", "axes")
#: Generated value lists an axis may give instead of a list.
GENERATORS = ("values", "linspace", "logspace", "range")
#: Most points (and most values of one axis) a sweep may have: checked before any value or
#: point is made, so a typo such as ``{range = [0, 1000000]}`` is an error at once.
MAX_POINTS = 10_000

#: A base experiment: a [`cram.ExperimentConfig`][cram.ExperimentConfig] (anything with ``to_dict()``), a
#: config dict, or the path of an experiment file.
BaseLike = Union[Any, Mapping[str, Any], str, Path]


@dataclass(frozen=True)
class Axis:
    """One swept field: its dotted ``path`` and the ``values`` it takes, in order."""

    path: str
    values: tuple[Any, ...]

    @property
    def segments(self) -> tuple[str, ...]:
        return tuple(self.path.split("."))


@dataclass(frozen=True)
class Point:
    """One experiment of a sweep: its number, the value of every axis, the complete
    experiment config, and ``key``, a hash of that config that names its result file."""

    index: int
    values: tuple[Any, ...]
    config: dict[str, Any] = field(repr=False, compare=False)
    key: str = ""

    def config_toml(self) -> str:
        return str(_cram.config_to_toml(self.config))


# -- paths -----------------------------------------------------------------------------------
def _describe(prefix: Sequence[str]) -> str:
    return ".".join(prefix) if prefix else "the experiment"


def _children(node: Any) -> list[str]:
    if isinstance(node, Mapping):
        return [str(k) for k in node]
    if isinstance(node, list):
        return [str(i) for i in range(len(node))]
    return []


def _check_path(config: Mapping[str, Any], axis: str, segments: Sequence[str]) -> None:
    """Raise a [`ConfigError`][cram.ConfigError] naming ``axis`` unless every branch of ``segments``
    reaches an existing field of ``config``."""
    if not segments or any(s == "" for s in segments):
        raise ConfigError(f"axis {axis!r}: not a dotted path of fields (e.g. 'controller.epsilon')")

    def walk(node: Any, i: int, prefix: list[str]) -> None:
        if i == len(segments):
            return
        seg = segments[i]
        where = _describe(prefix)
        if isinstance(node, Mapping):
            if seg == "*":
                if not node:
                    raise ConfigError(f"axis {axis!r}: {where} is an empty table, '*' matches nothing")
                for k, v in node.items():
                    walk(v, i + 1, [*prefix, str(k)])
            elif seg in node:
                walk(node[seg], i + 1, [*prefix, seg])
            else:
                raise ConfigError(
                    f"axis {axis!r}: {where} has no field {seg!r} (its fields: {', '.join(_children(node))})"
                )
        elif isinstance(node, list):
            if seg == "*":
                if not node:
                    raise ConfigError(f"axis {axis!r}: {where} is an empty list, '*' matches nothing")
                for j, v in enumerate(node):
                    walk(v, i + 1, [*prefix, str(j)])
            elif seg.isdigit() and int(seg) < len(node):
                walk(node[int(seg)], i + 1, [*prefix, seg])
            else:
                raise ConfigError(
                    f"axis {axis!r}: {where} is a list of {len(node)}; {seg!r} is not an index "
                    f"0..{len(node) - 1} or '*'"
                )
        else:
            raise ConfigError(
                f"axis {axis!r}: {where} is a value ({json.dumps(node)}), it has no field {seg!r}"
            )

    walk(config, 0, [])


def concrete_paths(config: Mapping[str, Any], segments: Sequence[str]) -> list[tuple[str, ...]]:
    """Every field ``segments`` sets in ``config``, its wildcards expanded (the path must
    exist, see `_check_path()`)."""
    out: list[tuple[str, ...]] = []

    def walk(node: Any, i: int, prefix: tuple[str, ...]) -> None:
        if i == len(segments):
            out.append(prefix)
            return
        seg = segments[i]
        if seg == "*":
            keys = [str(k) for k in node] if isinstance(node, Mapping) else [str(j) for j in range(len(node))]
        else:
            keys = [seg]
        for k in keys:
            child = node[int(k)] if isinstance(node, list) else node[k]
            walk(child, i + 1, (*prefix, k))

    walk(config, 0, ())
    return out


def _check_disjoint(config: Mapping[str, Any], axes: Sequence[Axis]) -> None:
    """Raise a `ConfigError` if two axes set the same field (the same path, one inside
    the other, or wildcards meeting): the later would silently overwrite the earlier, and
    points whose rows differ would be one experiment."""
    fields = [(path, a.path) for a in axes for path in concrete_paths(config, a.segments)]
    owner: dict[tuple[str, ...], str] = {}
    for path, axis in fields:
        if owner.setdefault(path, axis) != axis:
            raise ConfigError(f"axes {owner[path]!r} and {axis!r} overlap: both set {'.'.join(path)}")
    for path, axis in fields:
        for k in range(1, len(path)):
            other = owner.get(path[:k])
            if other is not None and other != axis:
                raise ConfigError(
                    f"axes {other!r} and {axis!r} overlap: {'.'.join(path)} is inside {'.'.join(path[:k])}"
                )


def set_path(config: dict[str, Any], segments: Sequence[str], value: Any) -> None:
    """Set the field at ``segments`` (``*`` for every element) to a copy of ``value``, in
    place. The path must exist (see `_check_path()`)."""
    node: Any = config
    head, last = segments[:-1], segments[-1]
    for i, seg in enumerate(head):
        if seg == "*":
            items = node.values() if isinstance(node, Mapping) else node
            for child in items:
                set_path(child, segments[i + 1 :], value)
            return
        node = node[int(seg)] if isinstance(node, list) else node[seg]
    if last == "*":
        keys: Iterable[Any] = list(node) if isinstance(node, Mapping) else range(len(node))
        for k in keys:
            node[k] = copy.deepcopy(value)
    elif isinstance(node, list):
        node[int(last)] = copy.deepcopy(value)
    else:
        node[last] = copy.deepcopy(value)


# -- values ----------------------------------------------------------------------------------
def _too_many(axis: str, count: int) -> ConfigError:
    return ConfigError(f"axis {axis!r}: {count} values, more than the {MAX_POINTS} a sweep may have")


def _generated(axis: str, spec: Mapping[str, Any], unique: bool = True) -> tuple[Any, ...]:
    kinds = [k for k in spec if k in GENERATORS]
    unknown = [k for k in spec if k not in GENERATORS]
    if unknown or len(kinds) != 1:
        raise ConfigError(
            f"axis {axis!r}: give a list of values or a table with one of {', '.join(GENERATORS)}"
            + (f" (unknown: {', '.join(map(repr, unknown))})" if unknown else "")
        )
    kind = kinds[0]
    args = spec[kind]
    if kind == "values":
        return _values(axis, args, unique)
    if not isinstance(args, list) or not all(
        isinstance(a, (int, float)) and not isinstance(a, bool) for a in args
    ):
        raise ConfigError(f"axis {axis!r}: {kind} takes a list of numbers, got {args!r}")
    if kind == "range":
        if len(args) not in (2, 3) or not all(isinstance(a, int) for a in args):
            raise ConfigError(f"axis {axis!r}: range takes [start, stop] or [start, stop, step] integers")
        if len(args) == 3 and args[2] == 0:
            raise ConfigError(f"axis {axis!r}: range step must not be 0")
        values = range(*args)
        if len(values) > MAX_POINTS:
            raise _too_many(axis, len(values))
        return _values(axis, list(values), unique)
    if len(args) != 3 or not isinstance(args[2], int) or args[2] < 1:
        raise ConfigError(f"axis {axis!r}: {kind} takes [start, stop, count] with a positive integer count")
    start, stop, count = float(args[0]), float(args[1]), int(args[2])
    if count > MAX_POINTS:
        raise _too_many(axis, count)
    if not (math.isfinite(start) and math.isfinite(stop)):
        raise ConfigError(f"axis {axis!r}: {kind} bounds must be finite, got {args!r}")
    steps = [start + (stop - start) * i / (count - 1) if count > 1 else start for i in range(count)]
    if kind == "logspace":  # exponents of ten, as numpy.logspace
        if max(abs(start), abs(stop)) > 307:
            raise ConfigError(
                f"axis {axis!r}: logspace exponents must be within ±307 (floats end near 1e308), got {args}"
            )
        steps = [float(10.0**s) for s in steps]
    return tuple(steps)


def _values(axis: str, values: Any, unique: bool = True) -> tuple[Any, ...]:
    """An axis's values as plain data; with ``unique`` (a product's axis) no value twice
    (a zip's axis may repeat values: its points are the tuples, checked by the sweep)."""
    if isinstance(values, Mapping):
        return _generated(axis, values, unique)
    if isinstance(values, (str, bytes)) or not isinstance(values, Iterable):
        raise ConfigError(f"axis {axis!r}: expected a list of values, got {values!r}")
    out = tuple(_plain(axis, v) for v in values)
    if not out:
        raise ConfigError(f"axis {axis!r}: no values")
    if len(out) > MAX_POINTS:
        raise _too_many(axis, len(out))
    if unique:
        seen: set[str] = set()
        for v in out:
            text = json.dumps(v, sort_keys=True)
            if text in seen:
                raise ConfigError(f"axis {axis!r}: the value {text} is listed twice")
            seen.add(text)
    return out


def _plain(axis: str, value: Any) -> Any:
    """``value`` as plain data (numbers, strings, booleans, lists, tables), so it survives
    pickling to a worker and TOML and JSON alike."""
    if hasattr(value, "item") and callable(value.item) and getattr(value, "ndim", None) == 0:
        value = value.item()  # a NumPy scalar
    elif hasattr(value, "tolist") and callable(value.tolist):
        value = value.tolist()
    if isinstance(value, bool) or isinstance(value, (int, str)):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ConfigError(f"axis {axis!r}: the value {value!r} is not finite")
        return value
    if isinstance(value, (list, tuple)):
        return [_plain(axis, v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): _plain(axis, v) for k, v in value.items()}
    raise ConfigError(f"axis {axis!r}: the value {value!r} is a {type(value).__name__}, not plain data")


def value_text(value: Any) -> str:
    """A value as shown in tables: numbers with ``repr`` (they read back exactly), strings as
    they are, lists and tables as JSON."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return value
    return json.dumps(value, sort_keys=True)


# -- the sweep -------------------------------------------------------------------------------
def _base_dict(base: Any) -> dict[str, Any]:
    if isinstance(base, (str, Path)):
        from ..experiment import ExperimentConfig

        return ExperimentConfig.from_toml(base).to_dict()
    if hasattr(base, "to_dict"):
        return dict(base.to_dict())
    if isinstance(base, Mapping):
        return dict(base)
    raise TypeError(
        f"`base` must be an ExperimentConfig, a config dict or a TOML path, got {type(base).__name__}"
    )


def _normalise(config: dict[str, Any], context: str) -> dict[str, Any]:
    try:
        return dict(_cram.normalize_config(config))
    except ConfigError as e:
        raise ConfigError(f"{context}: {e}") from None


def config_key(config: Mapping[str, Any]) -> str:
    """A short hash of a complete config: the same experiment has the same key whichever
    sweep, order or machine it comes from."""
    text = str(_cram.config_to_toml(dict(config)))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


class Sweep:
    """A base experiment and axes over its fields, combined as a ``"product"`` (every
    combination, the last axis varying fastest) or ``"zip"`` (axes of equal length, taken
    together). ``trials`` overrides the base's number of trials.

    Construction checks every path and value and builds every point's config, so an error
    (naming the axis and the field) comes before anything runs."""

    def __init__(
        self,
        base: BaseLike,
        axes: Mapping[str, Any] | Sequence[Axis],
        *,
        combine: str = "product",
        trials: int | None = None,
        name: str | None = None,
    ):
        if combine not in COMBINES:
            raise ConfigError(f"combine must be one of {', '.join(COMBINES)}, got {combine!r}")
        if trials is not None and (isinstance(trials, bool) or not isinstance(trials, int) or trials < 1):
            raise ConfigError(f"trials must be a positive integer, got {trials!r}")
        raw = _base_dict(base)
        if trials is not None:
            raw["trials"] = trials
        self.base: dict[str, Any] = _normalise(raw, "base experiment")
        unique = combine == "product"
        if isinstance(axes, Mapping):
            axis_list = [Axis(str(p), _values(str(p), v, unique)) for p, v in axes.items()]
        else:
            axis_list = [Axis(a.path, _values(a.path, a.values, unique)) for a in axes]
        if not axis_list:
            raise ConfigError("a sweep needs at least one axis")
        paths = [a.path for a in axis_list]
        if len(set(paths)) != len(paths):
            raise ConfigError(f"axes must differ, got {paths}")
        self.axes: tuple[Axis, ...] = tuple(axis_list)
        self.combine = combine
        self.name = name or str(self.base.get("name", "sweep"))
        for a in self.axes:
            _check_path(self.base, a.path, a.segments)
        _check_disjoint(self.base, self.axes)
        if combine == "zip":
            lengths = {a.path: len(a.values) for a in self.axes}
            if len(set(lengths.values())) != 1:
                shown = ", ".join(f"{p} has {n}" for p, n in lengths.items())
                raise ConfigError(f"zipped axes need the same number of values: {shown}")
            seen: dict[str, int] = {}
            for i, values in enumerate(zip(*(a.values for a in self.axes))):
                text = json.dumps(values, sort_keys=True)
                if text in seen:
                    raise ConfigError(f"zipped points {seen[text]} and {i} are the same: {text}")
                seen[text] = i
        else:
            count = math.prod(len(a.values) for a in self.axes)
            if count > MAX_POINTS:
                sizes = " × ".join(str(len(a.values)) for a in self.axes)
                raise ConfigError(
                    f"the product of the axes has {sizes} = {count} points, more than {MAX_POINTS}"
                )
        self.points: tuple[Point, ...] = tuple(self._build_points())

    def _combinations(self) -> Iterator[tuple[Any, ...]]:
        if self.combine == "zip":
            return iter(zip(*(a.values for a in self.axes)))
        return itertools.product(*(a.values for a in self.axes))

    def _build_points(self) -> Iterator[Point]:
        base = json.dumps(self.base)  # a JSON copy: the base is plain data, and this is faster
        for index, values in enumerate(self._combinations()):
            config = json.loads(base)
            for a, v in zip(self.axes, values):
                set_path(config, a.segments, v)
            try:
                config = dict(_cram.normalize_config(config))
            except ConfigError as e:
                raise self._blame(index, values, e) from None
            yield Point(index, tuple(values), config, config_key(config))

    def _blame(self, index: int, values: Sequence[Any], error: ConfigError) -> ConfigError:
        """The error of a bad point, naming the axis whose value is bad on its own (the
        others at their base values), or else the whole point."""
        for a, v in zip(self.axes, values):
            alone = copy.deepcopy(self.base)
            set_path(alone, a.segments, v)
            try:
                _cram.normalize_config(alone)
            except ConfigError as e:
                return ConfigError(f"axis {a.path!r} = {value_text(v)}: {e}")
        where = ", ".join(f"{a.path} = {value_text(v)}" for a, v in zip(self.axes, values))
        return ConfigError(f"point {index} ({where}): {error}")

    @property
    def trials(self) -> int:
        return int(self.base["trials"])

    def base_toml(self) -> str:
        """The base experiment as a complete experiment file."""
        return str(_cram.config_to_toml(self.base))

    def __len__(self) -> int:
        return len(self.points)

    def __repr__(self) -> str:
        axes = ", ".join(f"{a.path}×{len(a.values)}" for a in self.axes)
        return f"Sweep({self.name!r}, {self.combine} of {axes}: {len(self)} points, {self.trials} trials)"

    # -- files -----------------------------------------------------------------------------
    @classmethod
    def from_toml(cls, source: str | Path, *, trials: int | None = None) -> Sweep:
        """Read a sweep file (a path, or TOML text). ``base`` is an experiment file relative
        to the sweep file (or a ``[base]`` table, or ``preset = "E"``); ``[axes]`` maps quoted
        dotted paths to lists of values or to ``{linspace = [start, stop, count]}``,
        ``{logspace = [start_exponent, stop_exponent, count]}`` or ``{range = [start, stop]}``.
        ``trials`` here overrides the file's."""
        path: Path | None = None
        if isinstance(source, Path) or (isinstance(source, str) and "\n" not in source):
            path = Path(source)
            text = read_text(path, "sweep file")
        else:
            text = str(source)
        where = f"{path}: " if path is not None else ""
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise ConfigError(f"{where}not valid TOML: {e}") from None
        try:
            return cls._from_dict(data, path.parent if path is not None else Path.cwd(), path, trials)
        except ConfigError as e:
            raise ConfigError(f"{where}{e}") from None

    @classmethod
    def _from_dict(cls, data: dict[str, Any], folder: Path, path: Path | None, trials: int | None) -> Sweep:
        unknown = [k for k in data if k not in SWEEP_KEYS]
        if unknown:
            raise ConfigError(
                f"unknown key{'s' if len(unknown) > 1 else ''} {', '.join(map(repr, unknown))} "
                f"(a sweep file has {', '.join(SWEEP_KEYS)})"
            )
        given = [k for k in ("base", "preset") if k in data]
        if len(given) != 1:
            raise ConfigError(
                "give the base experiment as exactly one of `base` (a file or a table) or `preset`"
            )
        base: Any
        if "preset" in data:
            preset = data["preset"]
            if not isinstance(preset, str):
                raise ConfigError(f'preset must be a string such as "E", got {preset!r}')
            try:
                base = _cram.default_config(preset.upper() if len(preset) == 1 else preset)
            except ValueError as e:  # ConfigError too
                raise ConfigError(f"preset: {e}") from None
        elif isinstance(data["base"], str):
            base_path = folder / data["base"]
            if not base_path.is_file():
                raise ConfigError(f"base: no experiment file {base_path}")
            base = base_path
        elif isinstance(data["base"], Mapping):
            base = dict(data["base"])
        else:
            raise ConfigError(f"base must be an experiment file name or a table, got {data['base']!r}")
        axes = data.get("axes")
        if not isinstance(axes, Mapping) or not axes:
            raise ConfigError('no [axes] table: add e.g. [axes] "controller.epsilon" = [0.01, 0.1]')
        file_trials = data.get("trials")
        name = data.get("name")
        if name is not None and not isinstance(name, str):
            raise ConfigError(f"name must be a string, got {name!r}")
        default_name = path.stem if path is not None else None
        return cls(
            base,
            dict(axes),
            combine=data.get("combine", "product"),
            trials=trials if trials is not None else file_trials,
            name=name or default_name,
        )


__all__ = ["Axis", "Point", "Sweep", "COMBINES", "set_path", "value_text", "config_key"]
