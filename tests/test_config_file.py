"""The commented experiment file (``cram config``): every field carries a comment taken from
the core's schema of the config (the Rust doc comments, through ``_cram.config_schema()``), short
arrays stay on one line, and the file reads back to exactly the config it was written from."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from cram import _cram, config_file
from cram.experiment import ExperimentConfig

PRESETS = ("A", "B", "C", "D", "E", "model_based", "motor_pd", "rigid_neuroadaptive", "joint_pd")


def test_the_schema_comes_from_the_native_module_and_nothing_reads_rust_sources():
    schema = _cram.config_schema()
    assert schema["root"] == "ExperimentConfig"
    elastic = dict((k, payload) for k, _, payload in schema["tagged"]["ArmConfig"])["elastic"]
    assert elastic["stiffness"] == {
        "type": None,
        "doc": "Joint stiffnesses, the diagonal of K, N·m/rad.",
        "unit": "N·m/rad",
        "unit_in_doc": True,
    }
    kinds = [k for k, _, _ in schema["tagged"]["ControllerConfig"]]
    assert kinds == [k for k, _ in _cram.CONTROLLER_KINDS]
    assert schema["choices"]["OffsetScheme"] == ["uniform", "asymmetric"]
    package = Path(config_file.__file__).parent
    assert not (package / "_field_docs.py").exists()
    for source in package.rglob("*.py"):
        assert "crates/cram-core" not in source.read_text(encoding="utf-8"), source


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
