r"""The experiment file as a person reads it (``cram config``): TOML with a comment above every
field giving its meaning and unit, short arrays on one line, and every number written so that
it reads back bit for bit.

The meanings and units are the core's schema of the config (``_cram.config_schema()``, made from
the doc comments of the Rust config types, the single source). Where a doc comment states no unit
because the unit follows from the equation (a feedback gain), the schema gives it and the comment
shows it in brackets before the meaning.

Examples:
    >>> from cram.experiment import ExperimentConfig
    >>> text = commented_toml(ExperimentConfig.paper("motor_pd").to_dict())
    >>> print(text.split("[controller]")[1].split("\n\n")[0].strip())  # doctest: +ELLIPSIS
    # PD on the motor angles of the elastic arm. One of: neuroadaptive, model_based, motor_pd, ...
    kind = "motor_pd"
    # Proportional gain per joint, N·m/rad.
    kp = [45.0, 20.0]
    # Derivative gain per joint, N·m·s/rad.
    kd = [6.0, 2.8]
    >>> ExperimentConfig.from_toml(text) == ExperimentConfig.paper("motor_pd")
    True
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

from . import _cram

_SCHEMA: dict[str, Any] = _cram.config_schema()
# Type -> field -> its row: {"type", "doc", "unit", "unit_in_doc"}.
STRUCTS: dict[str, dict[str, dict[str, Any]]] = _SCHEMA["structs"]
# Tagged enum -> kind -> (its doc, the payload: a type's name, a table of fields, or None).
TAGGED: dict[str, dict[str, tuple[str, Any]]] = {
    name: {kind: (doc, payload) for kind, doc, payload in kinds} for name, kinds in _SCHEMA["tagged"].items()
}
# Enum of plain values -> the values.
CHOICES: dict[str, list[str]] = _SCHEMA["choices"]
_NO_FIELD: dict[str, Any] = {"type": None, "doc": "", "unit": None, "unit_in_doc": False}

INLINE_ITEMS = 16
"""Arrays of up to this many numbers are written on one line."""


def toml_value(value: Any) -> str:
    """``value`` (a bool, number, string or list of them) as TOML; floats in their shortest
    form that reads back to the same double."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, (list, tuple)):
        items = [toml_value(v) for v in value]
        if len(items) <= INLINE_ITEMS:
            return "[" + ", ".join(items) + "]"
        return "[\n" + "".join(f"    {item},\n" for item in items) + "]"
    raise TypeError(f"cannot write a {type(value).__name__} to TOML")


def _comment(doc: str, unit: str | None, choices: list[str] | None) -> str:
    text = f"[{unit}] {doc}" if unit else doc
    if choices:
        text += " One of: " + ", ".join(choices) + "."
    return "# " + " ".join(text.split())


def _fields_of(type_name: str, table: Mapping[str, Any]) -> tuple[dict[str, dict[str, Any]], str | None]:
    """The fields of a struct, or of the variant of a tagged enum that ``table["kind"]``
    names; and the comment of ``kind`` (the variant's doc and the other kinds)."""
    if type_name in TAGGED:
        variants = TAGGED[type_name]
        kind = str(table.get("kind"))
        doc, payload = variants.get(kind, ("", None))
        kind_doc = _comment(doc or "The kind of this section.", None, list(variants))
        if isinstance(payload, str):
            return dict(STRUCTS.get(payload, {})), kind_doc
        return dict(payload or {}), kind_doc
    return dict(STRUCTS.get(type_name, {})), None


def _write_table(out: list[str], header: str | None, type_name: str, table: Mapping[str, Any]) -> None:
    fields, kind_doc = _fields_of(type_name, table)
    if header is not None:
        out.append(header)
    nested: list[tuple[str, str, Any]] = []
    for key, value in table.items():
        if key == "kind" and kind_doc is not None:
            out.append(kind_doc)
            out.append(f"kind = {toml_value(value)}")
            continue
        row = fields.get(key, _NO_FIELD)
        field_type = row["type"] or ""
        if isinstance(value, Mapping) or (
            isinstance(value, list) and value and isinstance(value[0], Mapping)
        ):
            nested.append((key, field_type, value))
            continue
        shown_unit = None if row["unit_in_doc"] else row["unit"]
        comment = _comment(row["doc"] or key.replace("_", " "), shown_unit, CHOICES.get(field_type))
        if value is None:  # TOML has no null: the field is left out, and takes its default
            out.append(comment)
            out.append(f"# {key} is not set")
            continue
        out.append(comment)
        out.append(f"{key} = {toml_value(value)}")
    prefix = "" if header is None else header.strip("[]") + "."
    for key, field_type, value in nested:
        doc = fields.get(key, _NO_FIELD)["doc"]
        if isinstance(value, Mapping):
            out.append("")
            out.append(_comment(doc or key, None, None))
            _write_table(out, f"[{prefix}{key}]", field_type, value)
        else:
            for n, item in enumerate(value, start=1):
                out.append("")
                out.append(_comment(doc or key, None, None) + f" ({n} of {len(value)})")
                _write_table(out, f"[[{prefix}{key}]]", field_type, item)


def field_unit(config: Mapping[str, Any], path: str) -> str | None:
    """The unit of the field at the dotted ``path`` of an experiment config (``"trial.period"``
    → ``"s"``; ``*`` stands for every item of a list, as in sweep axes), from the core's
    schema; None when the field has no unit (a count, a flag) or is unknown.

    ```python
    from cram import ExperimentConfig
    from cram.config_file import field_unit
    config = ExperimentConfig.paper("E").to_dict()
    assert field_unit(config, "trial.period") == "s"
    assert field_unit(config, "controller.g3") == "N·m·s/rad"
    assert field_unit(config, "controller.networks.*.layers") is None
    ```
    """
    type_name: str = _SCHEMA["root"]
    row: dict[str, Any] = _NO_FIELD
    table: Any = config
    for segment in path.split("."):
        if segment == "*" or segment.isdigit():
            if not isinstance(table, list) or not table:
                return None
            table = table[0 if segment == "*" else min(int(segment), len(table) - 1)]
            continue
        if not isinstance(table, Mapping):
            return None
        fields, _ = _fields_of(type_name, table)
        if segment not in fields:
            return None
        row = fields[segment]
        type_name, table = row["type"] or "", table.get(segment)
    unit = row["unit"]
    return str(unit) if unit else None


def commented_toml(config: Mapping[str, Any]) -> str:
    """One experiment's config (``ExperimentConfig.to_dict()``) as a commented TOML file that
    [`cram.ExperimentConfig.from_toml()`][cram.ExperimentConfig.from_toml] reads back to the same config."""
    out: list[str] = [
        "# A cram experiment: every field may be left out (it takes the paper's value); unknown",
        "# fields are errors. `cram run FILE.toml` runs it.",
    ]
    _write_table(out, None, _SCHEMA["root"], config)
    return "\n".join(out).replace("\n\n\n", "\n\n") + "\n"


__all__ = ["commented_toml", "toml_value", "field_unit"]
