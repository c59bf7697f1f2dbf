"""The commented experiment file (``cram config``): every field carries a comment taken from
the Rust doc comments, short arrays stay on one line, and the file reads back to exactly the
config it was written from. Run as a script, this file regenerates
``python/cram/_field_docs.py`` from ``crates/cram-core/src``."""

from __future__ import annotations

import math
import pprint
import re
import sys
from pathlib import Path

import pytest

from cram import _field_docs, config_file
from cram.experiment import ExperimentConfig

ROOT = Path(__file__).resolve().parent.parent
SOURCES = ROOT / "crates" / "cram-core" / "src"
GENERATED = ROOT / "python" / "cram" / "_field_docs.py"
PRESETS = ("A", "B", "C", "D", "E", "model_based", "pd", "rigid", "rigid_pd")


# -- the extraction of the doc comments ------------------------------------------------------
def _snake(name: str) -> str:
    return re.sub(r"(?<!^)([A-Z])", r"_\1", name).lower()


def _type_name(rust: str) -> str:
    """The config type a field's Rust type names: `[NetworkConfig; 3]` → NetworkConfig,
    `Option<f64>` → f64, `ArmConfig` → ArmConfig, `SVector<f64, N>` → SVector."""
    rust = rust.strip().rstrip(",")
    array = re.match(r"^\[\s*([^;\]]+)\s*;", rust)
    if array:
        return _type_name(array.group(1))
    option = re.match(r"^Option<(.*)>$", rust)
    if option:
        return _type_name(option.group(1))
    return re.split(r"[<\s]", rust, maxsplit=1)[0]


def extract(root: Path) -> dict[str, dict]:
    """``structs``: name → field → (type, doc); ``tagged``: enum name → kind → (doc, payload:
    a struct name, a dict of fields, or None); ``choices``: enum name → its unit variants'
    serde names. From every ``pub struct`` and ``pub enum`` under ``root``; a doc is the
    field's ``///`` lines joined."""
    structs: dict[str, dict[str, tuple[str, str]]] = {}
    tagged: dict[str, dict[str, tuple[str, object]]] = {}
    choices: dict[str, list[str]] = {}
    for path in sorted(root.rglob("*.rs")):
        lines = path.read_text(encoding="utf-8").splitlines()
        attrs: list[str] = []
        i = 0
        while i < len(lines):
            line = lines[i]
            if line.startswith("#["):
                attrs.append(line)
            struct = re.match(r"^pub struct (\w+)(?:<[^>]*>)?\s*\{\s*$", line)
            enum = re.match(r"^pub enum (\w+)(?:<[^>]*>)?\s*\{\s*$", line)
            if struct or enum:
                body, j = [], i + 1
                while j < len(lines) and not lines[j].startswith("}"):
                    body.append(lines[j])
                    j += 1
                if struct:
                    fields = _fields(body)
                    if fields:
                        structs[struct.group(1)] = fields
                else:
                    assert enum is not None
                    snake = any('rename_all = "snake_case"' in a for a in attrs)
                    variants = _variants(body, snake)
                    if any('tag = "kind"' in a for a in attrs):
                        tagged[enum.group(1)] = variants
                    elif snake and variants and all(p is None for _, p in variants.values()):
                        choices[enum.group(1)] = list(variants)
                i = j
            if not line.startswith("#["):
                attrs = []
            i += 1
    # Only the types an experiment file reaches.
    reached: set[str] = set()
    todo = ["ExperimentConfig"]
    while todo:
        name = todo.pop()
        if name in reached:
            continue
        reached.add(name)
        for field_type, _ in structs.get(name, {}).values():
            todo.append(field_type)
        for _, payload in tagged.get(name, {}).values():
            if isinstance(payload, str):
                todo.append(payload)
            elif isinstance(payload, dict):
                todo.extend(field_type for field_type, _ in payload.values())
    return {
        "structs": {k: v for k, v in structs.items() if k in reached},
        "tagged": {k: v for k, v in tagged.items() if k in reached},
        "choices": {k: v for k, v in choices.items() if k in reached},
    }


def _fields(body: list[str], indent: str = "    ") -> dict[str, tuple[str, str]]:
    fields: dict[str, tuple[str, str]] = {}
    doc: list[str] = []
    for line in body:
        s = line.strip()
        if not line.startswith(indent) or line.startswith(indent + " "):
            continue  # deeper lines belong to something else
        if s.startswith("///"):
            doc.append(s[3:].strip())
        elif s.startswith("#["):
            continue
        else:
            m = re.match(r"(?:pub )?(\w+):\s*(.+?),?$", s)
            if m and doc:
                fields[m.group(1)] = (_type_name(m.group(2)), " ".join(doc))
            doc = []
    return fields


def _variants(body: list[str], snake: bool) -> dict[str, tuple[str, object]]:
    variants: dict[str, tuple[str, object]] = {}
    doc: list[str] = []
    k = 0
    while k < len(body):
        line = body[k]
        s = line.strip()
        if line.startswith("    ") and not line.startswith("     "):
            if s.startswith("///"):
                doc.append(s[3:].strip())
            elif not s.startswith("#["):
                m = re.match(r"(\w+)\s*(\((.*)\))?\s*(\{)?\s*,?$", s)
                if m:
                    name = _snake(m.group(1)) if snake else m.group(1)
                    payload: object = None
                    if m.group(3):
                        payload = _type_name(m.group(3))
                    elif m.group(4):
                        inner = []
                        k += 1
                        while not body[k].strip().startswith("}"):
                            inner.append(body[k][4:])
                            k += 1
                        payload = _fields(inner)
                    variants[name] = (" ".join(doc), payload)
                doc = []
        k += 1
    return variants


def generate() -> str:
    table = extract(SOURCES)
    # Types in name order (stable when files move), fields and variants in source order.
    structs, tagged, choices = (
        pprint.pformat(dict(sorted(table[k].items())), width=110, sort_dicts=False) for k in table
    )
    return (
        '"""The doc comments of the config types, as ``cram config`` comments the fields.\n\n'
        "Generated from ``crates/cram-core/src`` by ``python tests/test_config_file.py``; do not\n"
        'edit: change the Rust doc comments and regenerate (a test checks the two agree)."""\n\n'
        "from __future__ import annotations\n\nfrom typing import Any\n\n"
        "# Type -> field -> (its type, its doc).\n"
        f"STRUCTS: dict[str, dict[str, tuple[str, str]]] = {structs}\n\n"
        "# Tagged enum -> kind -> (its doc, the payload: a type, a table of fields, or None).\n"
        f"TAGGED: dict[str, dict[str, tuple[str, Any]]] = {tagged}\n\n"
        "# Enum of plain values -> the values.\n"
        f"CHOICES: dict[str, list[str]] = {choices}\n"
    )


# -- tests -----------------------------------------------------------------------------------
@pytest.mark.skipif(not SOURCES.is_dir(), reason="needs the Rust sources")
def test_generated_table_matches_the_rust_doc_comments():
    table = extract(SOURCES)
    assert table["structs"] == _field_docs.STRUCTS, "run `python tests/test_config_file.py` to regenerate"
    assert table["tagged"] == _field_docs.TAGGED and table["choices"] == _field_docs.CHOICES
    assert _field_docs.STRUCTS["ElasticArmConfig"]["stiffness"] == (
        "SVector",
        "Joint stiffnesses, the diagonal of K, N·m/rad.",
    )
    assert _field_docs.TAGGED["ArmConfig"]["rigid"] == ("The rigid arm (Section 2).", "RigidArmConfig")
    assert _field_docs.CHOICES["OffsetScheme"] == ["uniform", "asymmetric"]


@pytest.mark.parametrize("preset", PRESETS)
def test_every_field_is_commented_and_the_file_round_trips(preset: str):
    config = ExperimentConfig.paper(preset)
    text = config_file.commented_toml(config.to_dict())
    lines = text.splitlines()
    keys = [i for i, line in enumerate(lines) if re.match(r"^[a-z_0-9]+ = ", line)]
    assert len(keys) >= 20
    for i in keys:
        assert lines[i - 1].startswith("# "), f"no comment above {lines[i]!r}"
        assert len(lines[i - 1]) > 8
    assert all(not line.rstrip().endswith("[") for line in lines)  # short arrays inline
    assert "link_masses = [1.0, 1.0]" in text or preset.startswith("rigid") is False
    back = ExperimentConfig.from_toml(text)
    assert back.to_dict() == config.to_dict()
    assert back == config


def test_units_and_meanings_are_shown():
    text = config_file.commented_toml(ExperimentConfig.paper("E").to_dict())
    assert "# Joint stiffnesses, the diagonal of K, N·m/rad.\nstiffness = [10.0, 5.0]" in text
    assert "# [1/s] Λ (diagonal) of `z1 = Λe1 + e2`.\nlambda = [2.0, 2.0]" in text
    assert "# Which arm model. One of: elastic (The elastic-joint arm (Section 3).)" in text or (
        'kind = "elastic"' in text and "The elastic-joint arm (Section 3)." in text
    )
    assert "One of: uniform, asymmetric." in text
    assert text.count("[[controller.networks]]") == 3


def test_exact_floats_and_odd_values_round_trip():
    config = ExperimentConfig.paper("E", trials=3, controller={"beta": 0.1 + 0.2, "epsilon": 1e-300})
    back = ExperimentConfig.from_toml(config_file.commented_toml(config.to_dict()))
    assert back.to_dict()["controller"]["beta"] == 0.1 + 0.2
    assert back.to_dict()["controller"]["epsilon"] == 1e-300
    assert config_file.toml_value(math.inf) == "inf" and config_file.toml_value(-math.inf) == "-inf"
    assert config_file.toml_value('a "b"\n') == '"a \\"b\\"\\n"'


def test_cli_config_prints_the_commented_file(capsys):
    from cram import cli

    assert cli.main(["config", "E"]) == 0
    out = capsys.readouterr().out
    assert out == config_file.commented_toml(ExperimentConfig.paper("E").to_dict())


if __name__ == "__main__":
    GENERATED.write_text(generate(), encoding="utf-8")
    print(f"wrote {GENERATED.relative_to(ROOT)}", file=sys.stderr)
