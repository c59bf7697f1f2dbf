"""Summary tables and result files of a study: CSV (exact numbers), Markdown (readable) and
a compressed ``.npz`` holding every metric, kept log and config.

``results`` is a ``dict[str, Results]`` (name → results, in table order) or one
[`Results`][cram.Results]. Trials are 1-based; negative numbers count back from each
experiment's last trial, so ``trials=(1, 10, -1)`` is the first, the tenth and the last.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ._files import CorruptFileError, load_npz, write_atomic
from ._study import ResultsLike, as_study, is_task_space
from .results import METRICS, UNITS, Results, from_arrays

COLUMNS = ("name", "trial", "status", *METRICS)
"""Columns of [`summary_rows()`][cram.report.summary_rows] and of ``summary.csv``, in order."""

CSV_HEADER = tuple(f"{c} [{UNITS[c]}]" if UNITS.get(c) else c for c in COLUMNS)
"""The header of ``summary.csv``: [`COLUMNS`][cram.report.COLUMNS] with each metric's SI unit, e.g.
``rms_tip_error [m]`` (a metric without a unit, such as the weight norm, is bare)."""

NAMES_KEY = "__names__"
"""Key of the experiment names, in order, in a results ``.npz``."""
_CONFIG_KEY = "config_toml"
_INTERRUPTED_KEY = "interrupted"
#: ``"{name}/realization{k}/{metric}"``: the metrics of realization k ≥ 1.
_REALIZATION_KEY = "realization"


def _resolve(r: Results, k: int) -> int | None:
    """Absolute trial number of ``k`` in ``r``, or None when out of range."""
    k = int(k)
    absolute = r.trials + 1 + k if k < 0 else k
    return absolute if 1 <= absolute <= r.trials else None


def _trial_numbers(r: Results, trials: Iterable[int]) -> list[int]:
    out: list[int] = []
    for k in trials:
        a = _resolve(r, k)
        if a is not None and a not in out:
            out.append(a)
    return out


# -- rows and CSV ----------------------------------------------------------------------------
def summary_rows(results: ResultsLike, trials: Sequence[int] = (1, 10, -1)) -> list[dict[str, Any]]:
    """One row per experiment and trial: ``name``, ``trial`` (absolute), ``status`` and every
    metric of [`cram.results.METRICS`][cram.METRICS] (SI units, as Python numbers). Trials outside an
    experiment's range are skipped, and a trial named twice (10 and −1 of a 10-trial run)
    appears once."""
    rows: list[dict[str, Any]] = []
    for name, r in as_study(results).items():
        for k in _trial_numbers(r, trials):
            row: dict[str, Any] = {"name": name, "trial": k}
            row.update(r.at(k))
            rows.append({c: row[c] for c in COLUMNS})
    return rows


def _csv_value(v: Any) -> str:
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))  # shortest string that reads back to the same double
    return "" if v is None else str(v)


def write_summary_csv(results: ResultsLike, path: str | Path, trials: Sequence[int] = (1, 10, -1)) -> Path:
    """Write [`summary_rows()`][cram.report.summary_rows] as CSV. Floats are written with ``repr``, so
    ``float(cell)`` gives back exactly the results' numbers (``nan`` and ``inf`` included)."""
    text = io.StringIO(newline="")
    writer = csv.writer(text)
    writer.writerow(CSV_HEADER)
    for row in summary_rows(results, trials):
        writer.writerow([_csv_value(row[c]) for c in COLUMNS])
    return write_atomic(path, text.getvalue().encode("utf-8"))


def read_summary_csv(path: str | Path) -> list[dict[str, Any]]:
    """Read a CSV written by [`write_summary_csv()`][cram.report.write_summary_csv] back into rows
    with the same keys ([`COLUMNS`][cram.report.COLUMNS], the units dropped) and types (trial
    and integer metrics as ``int``, the other metrics as ``float``)."""
    ints = {"trial", "stored_cells", "steps"}
    rows = []
    with Path(path).open(newline="", encoding="utf-8") as f:
        for raw in csv.DictReader(f):
            row: dict[str, Any] = {}
            for column, text in raw.items():
                key = column.split(" [", 1)[0]
                if key in ("name", "status"):
                    row[key] = text
                elif key in ints:
                    row[key] = int(text)
                else:
                    row[key] = float(text)
            rows.append(row)
    return rows


# -- Markdown --------------------------------------------------------------------------------
def _fmt(v: float, scale: float = 1.0) -> str:
    if v is None:
        return "—"
    x = float(v) * scale
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "∞" if x > 0 else "−∞"
    return f"{x:.4g}"


def _count(v: float) -> str:
    """A count, or a dash where it is undefined (no realization completed the trial)."""
    return "—" if v is None or not math.isfinite(float(v)) else str(int(v))


def _status_text(r: Results, last: int | None) -> str:
    bad = [(i + 1, s) for i, s in enumerate(r.status) if s != "completed"]
    parts = []
    if bad:
        k, s = bad[0]
        parts.append(f"{s} at trial {k}")
    if r.interrupted:
        parts.append(f"interrupted after trial {r.trials}")
    if not parts:
        parts.append("completed" if last is not None else "no trials")
    return "; ".join(parts)


def summary_markdown(results: ResultsLike, trials: Sequence[int] = (1, 10, -1)) -> str:
    """A Markdown table, one row per experiment: the RMS tip error at each trial of
    ``trials`` (for a joint-space task or an arm of other than two joints, see
    [`cram.plot.is_task_space()`][cram.plot.is_task_space]: the RMS joint error, and the
    tip's at the last of them), then the other metrics at the last of them, with a header
    saying what each column is."""
    results = as_study(results)
    joint_space = not is_task_space(results)
    trials = tuple(int(k) for k in trials) or (-1,)
    final = trials[-1]

    def trial_name(k: int) -> str:
        if k == -1:
            return "last trial"
        return f"trial {k}" if k > 0 else f"trial last{k + 1:+d}"

    final_name = "the last trial" if final == -1 else trial_name(final)
    if joint_space:
        err_cols = [f"RMS joint error, {trial_name(k)} [mrad]" for k in trials] + ["RMS tip error [mm]"]
    else:
        err_cols = [f"RMS error, {trial_name(k)} [mm]" for k in trials]
    cols = [
        "experiment",
        "trials",
        *err_cols,
        "peak error [mm]",
        "RMS velocity error [mm/s]",
        "residual vibration [mm/s]",
        "RMS torque [N·m]",
        "RMS torque increment [N·m]",
        "stored cells",
        "weight norm",
        "status",
    ]
    lines = [
        "# Summary",
        "",
        "Each row is one experiment; *trials* is the number of trials it ran. "
        + (
            f"*RMS joint error, trial k* is the RMS of the joint angle error ‖θ − θ_d‖ over trial k "
            f"(1-based); *RMS tip error* the RMS Cartesian tip position error over {final_name}. "
            if joint_space
            else "*RMS error, trial k* is the RMS Cartesian tip position error over trial k (1-based). "
        )
        + "The other columns are of "
        f"{final_name}: *peak error* is the largest tip position error; *RMS velocity error* the "
        f"RMS tip velocity error; *residual vibration* the RMS tip velocity error while the arm "
        f"holds after the stop; *RMS torque* the RMS motor torque and *RMS torque increment* the RMS "
        f"change of torque from one control period to the next (a chatter measure); *stored cells* "
        f"the network cells stored and *weight norm* the norm of all weights at the end of that "
        f"trial. *status* names the first trial that diverged or failed, if any. A dash marks a "
        f"trial the experiment did not run.",
        "",
        "| " + " | ".join(cols) + " |",
        "|" + "|".join(["---"] + ["---:"] * (len(cols) - 2) + ["---"]) + "|",
    ]
    for name, r in results.items():
        cells = [name.replace("|", "\\|"), str(r.trials)]
        headline = "rms_joint_error" if joint_space else "rms_tip_error"
        for k in trials:
            a = _resolve(r, k)
            cells.append(_fmt(_value(r, headline, a), 1e3) if a is not None else "—")
        a = _resolve(r, final)
        if joint_space:
            cells.append(_fmt(_value(r, "rms_tip_error", a), 1e3) if a is not None else "—")
        if a is None:
            cells += ["—"] * 7
        else:
            m = {metric: _value(r, metric, a) for metric in METRICS}
            cells += [
                _fmt(m["peak_tip_error"], 1e3),
                _fmt(m["rms_tip_velocity_error"], 1e3),
                _fmt(m["residual_vibration"], 1e3),
                _fmt(m["rms_torque"]),
                _fmt(m["rms_torque_increment"]),
                _count(m["stored_cells"]),
                _fmt(m["weight_norm"]),
            ]
        cells.append(_status_text(r, a))
        lines.append("| " + " | ".join(cells) + " |")
    multi = {n: r for n, r in results.items() if r.realizations}
    if multi:
        lines += ["", *band_markdown(multi, trials).splitlines()]
    return "\n".join(lines) + "\n"


def _value(r: Results, metric: str, trial: int) -> float:
    """Trial ``trial``'s ``metric``: the single run's, or the median over the realizations."""
    if r.realizations:
        return float(r.median(metric)[trial - 1])
    return float(r.metrics[metric][trial - 1])


#: The metrics `band_markdown()` and `band_rows()` give median and band of.
BAND_METRICS = (
    "rms_tip_error",
    "peak_tip_error",
    "rms_torque_increment",
    "peak_torque",
    "saturated_fraction",
    "residual_vibration",
)


def band_rows(results: ResultsLike, trials: Sequence[int] = (1, 10, -1)) -> list[dict[str, Any]]:
    """For every experiment with realizations, trial of ``trials`` and metric of
    :data:`cram.results.METRICS`: ``name``, ``trial``, ``metric``, ``realizations`` (K),
    ``completed`` (how many completed the trial), ``median``, ``p10`` and ``p90`` over the
    realizations that completed it."""
    rows: list[dict[str, Any]] = []
    for name, r in as_study(results).items():
        if not r.realizations:
            continue
        runs = r.runs
        n = max(x.trials for x in runs)
        done = r.completed()
        for k in trials:
            a = n + 1 + int(k) if int(k) < 0 else int(k)
            if not 1 <= a <= n:
                continue
            for metric in METRICS:
                low, high = r.band(metric)
                rows.append(
                    {
                        "name": name,
                        "trial": a,
                        "metric": metric,
                        "realizations": len(runs),
                        "completed": int(done[a - 1]),
                        "median": float(r.median(metric)[a - 1]),
                        "p10": float(low[a - 1]),
                        "p90": float(high[a - 1]),
                    }
                )
    return rows


def write_band_csv(results: ResultsLike, path: str | Path, trials: Sequence[int] = (1, 10, -1)) -> Path:
    """Write [`band_rows()`][cram.report.band_rows] as CSV (floats with ``repr``: exact)."""
    text = io.StringIO(newline="")
    writer = csv.writer(text)
    columns = ("name", "trial", "metric", "realizations", "completed", "median", "p10", "p90")
    writer.writerow(columns)
    for row in band_rows(results, trials):
        writer.writerow([_csv_value(row[c]) for c in columns])
    return write_atomic(path, text.getvalue().encode("utf-8"))


def band_markdown(results: ResultsLike, trials: Sequence[int] = (1, 10, -1)) -> str:
    """A Markdown table of the experiments run as several realizations: per trial of
    ``trials``, the median and the 10–90 % band of the main metrics, and the trials at which
    realizations diverged."""
    results = as_study(results)
    scale = {"rms_tip_error": 1e3, "peak_tip_error": 1e3, "residual_vibration": 1e3}
    units = {"rms_tip_error": "mm", "peak_tip_error": "mm", "residual_vibration": "mm/s"}
    names = {
        "rms_tip_error": "RMS error",
        "peak_tip_error": "peak error",
        "rms_torque_increment": "RMS torque increment [N·m]",
        "peak_torque": "peak torque [N·m]",
        "saturated_fraction": "saturated fraction",
        "residual_vibration": "residual vibration",
    }
    cols = ["experiment", "K", "trial", "completed"] + [
        f"{names[m]} [{units[m]}]" if m in units else names[m] for m in BAND_METRICS
    ]
    lines = [
        "## Realizations",
        "",
        "Experiments run as K realizations (initial states perturbed far below any sensor): each cell "
        "is the median over the realizations that completed the trial, with the 10–90 % band in "
        "brackets. The table above gives these medians too.",
        "",
        "| " + " | ".join(cols) + " |",
        "|" + "|".join(["---"] + ["---:"] * (len(cols) - 1)) + "|",
    ]
    diverged: list[str] = []
    for name, r in results.items():
        runs = r.runs
        n = max(x.trials for x in runs)
        done = r.completed()
        for k in trials:
            a = n + 1 + int(k) if int(k) < 0 else int(k)
            if not 1 <= a <= n:
                continue
            cells = [name.replace("|", "\\|"), str(len(runs)), str(a), str(int(done[a - 1]))]
            for m in BAND_METRICS:
                low, high = r.band(m)
                f = scale.get(m, 1.0)
                med = r.median(m)[a - 1]
                cells.append(f"{_fmt(med, f)} [{_fmt(low[a - 1], f)}, {_fmt(high[a - 1], f)}]")
            lines.append("| " + " | ".join(cells) + " |")
        trials_bad = r.divergence_trials()
        if any(t is not None for t in trials_bad):
            listed = ", ".join("—" if t is None else str(t) for t in trials_bad)
            diverged.append(f"- {name}: first diverged trial per realization: {listed}")
    if diverged:
        lines += ["", *diverged]
    return "\n".join(lines) + "\n"


def write_summary_md(results: ResultsLike, path: str | Path, trials: Sequence[int] = (1, 10, -1)) -> Path:
    """Write [`summary_markdown()`][cram.report.summary_markdown] to ``path``."""
    return write_atomic(path, summary_markdown(results, trials).encode("utf-8"))


# -- npz -------------------------------------------------------------------------------------
def _config_toml(config: Mapping[str, Any]) -> str:
    if not config:
        return ""
    from . import _cram

    return str(_cram.config_to_toml(dict(config)))


def _config_from_toml(text: str) -> dict[str, Any]:
    if not text.strip():
        return {}
    from . import _cram

    configs = _cram.configs_from_toml(text)
    return dict(configs[0])


def write_results_npz(results: ResultsLike, path: str | Path) -> Path:
    """Write every result (metrics, status, kept logs; keys ``"{name}/…"``), its config as
    TOML (``"{name}/config_toml"``) and the names in order (``"__names__"``) into one
    compressed ``.npz``. [`read_results_npz()`][cram.report.read_results_npz] reads it back."""
    results = as_study(results)
    arrays: dict[str, Any] = {NAMES_KEY: np.array(list(results), dtype=str)}
    for name, r in results.items():
        arrays.update(r.to_arrays(prefix=f"{name}/"))
        arrays[f"{name}/status"] = np.array(r.status, dtype=str)
        arrays[f"{name}/{_CONFIG_KEY}"] = np.array(_config_toml(r.config))
        arrays[f"{name}/{_INTERRUPTED_KEY}"] = np.array(bool(r.interrupted))
        for k, other in enumerate(r.realizations[1:], start=1):
            prefix = f"{name}/{_REALIZATION_KEY}{k}/"
            arrays.update({f"{prefix}{m}": v for m, v in other.metrics.items()})
            arrays[f"{prefix}status"] = np.array(other.status, dtype=str)
    data = io.BytesIO()  # a file object: np.savez would append ".npz" to another suffix
    np.savez_compressed(data, **arrays)
    return write_atomic(path, data.getvalue())


def _own_key(rest: str) -> bool:
    if rest in METRICS or rest in ("status", _CONFIG_KEY, _INTERRUPTED_KEY):
        return True
    head, _, field = rest.partition("/")
    return bool(field) and "/" not in field and head.startswith("trial") and head[5:].isdigit()


def read_results_npz(path: str | Path) -> dict[str, Results]:
    """Read a file written by [`write_results_npz()`][cram.report.write_results_npz]: name →
    [`Results`][cram.Results], in the order written, with metrics, status, kept logs, config and
    the ``interrupted`` flag."""
    files = load_npz(path, "results file")
    if NAMES_KEY not in files:
        raise CorruptFileError(f"{path}: not a cram results file (no {NAMES_KEY!r} entry)")
    out: dict[str, Results] = {}
    for name in (str(n) for n in files[NAMES_KEY]):
        prefix = f"{name}/"
        own = {
            k[len(prefix) :]: v
            for k, v in files.items()
            if k.startswith(prefix) and _own_key(k[len(prefix) :])
        }
        config_text = str(own.pop(_CONFIG_KEY, np.array("")))
        interrupted = bool(own.pop(_INTERRUPTED_KEY, np.array(False)))
        r = from_arrays(name, own, _config_from_toml(config_text))
        r.interrupted = interrupted
        others: dict[int, dict[str, np.ndarray]] = {}
        for key, v in files.items():
            rest = key[len(prefix) :] if key.startswith(prefix) else ""
            head, _, field = rest.partition("/")
            if head.startswith(_REALIZATION_KEY) and head[len(_REALIZATION_KEY) :].isdigit() and field:
                others.setdefault(int(head[len(_REALIZATION_KEY) :]), {})[field] = v
        if others:
            r.realizations = [r] + [from_arrays(name, others[k], r.config) for k in sorted(others)]
        out[name] = r
    return out


__all__ = [
    "COLUMNS",
    "CSV_HEADER",
    "summary_rows",
    "summary_markdown",
    "write_summary_csv",
    "read_summary_csv",
    "write_summary_md",
    "write_results_npz",
    "read_results_npz",
    "band_rows",
    "band_markdown",
    "write_band_csv",
    "BAND_METRICS",
]
