"""Sweep specs and files: axes, products and zips, generators, and the checks made before anything runs
(paths, values, sizes, overlaps); `cram sweep --dry-run` and usage errors."""

from __future__ import annotations

import pytest

import cram
from conftest import AXES_TOML, write_sweep_file
from cram import cli
from cram.errors import ConfigError
from cram.sweeps import Sweep


def test_product_order_and_wildcard(tiny):
    assert len(tiny) == 6
    assert [p.values for p in tiny.points] == [(e, n) for e in (0.001, 0.01, 0.1) for n in (5, 10)]
    for p in tiny.points:
        assert p.config["controller"]["epsilon"] == p.values[0]
        assert [net["layers"] for net in p.config["controller"]["networks"]] == [p.values[1]] * 3
        assert p.config["trials"] == 3
    assert len({p.key for p in tiny.points}) == 6


def test_zip_index_and_generators(base):
    s = Sweep(
        base,
        {"arm.tip_masses.1": [0.5, 1.0, 1.5], "controller.epsilon": {"logspace": [-3, -1, 3]}},
        combine="zip",
        trials=2,
    )
    assert [p.values for p in s.points] == [(0.5, 0.001), (1.0, 0.01), (1.5, 0.1)]
    assert [p.config["arm"]["tip_masses"] for p in s.points] == [[2.0, 0.5], [2.0, 1.0], [2.0, 1.5]]
    assert all(p.config["trials"] == 2 for p in s.points)
    assert Sweep(base, {"trials": {"range": [1, 4]}}).axes[0].values == (1, 2, 3)
    assert Sweep(base, {"controller.beta": {"linspace": [0.5, 1.5, 3]}}).axes[0].values == (0.5, 1.0, 1.5)


@pytest.mark.parametrize(
    "axes, needles",
    [
        ({"controller.epsilonn": [0.1]}, ["'controller.epsilonn'", "controller has no field 'epsilonn'"]),
        ({"controller.networks.3.layers": [5]}, ["networks is a list of 3", "'3'"]),
        ({"controller.epsilon.x": [5]}, ["controller.epsilon is a value", "no field 'x'"]),
        ({"trial.bounds.*.y": [5]}, ["trial.bounds.max_joint_error is a value"]),
        ({"controller.epsilon": [0.01, -1.0]}, ["axis 'controller.epsilon' = -1.0", "epsilon", "> 0"]),
        ({"controller.networks.*.layers": [5, 0]}, ["axis 'controller.networks.*.layers' = 0", "layers"]),
        ({"controller.epsilon": []}, ["'controller.epsilon': no values"]),
        ({"controller.epsilon": [0.1, 0.1]}, ["listed twice"]),
        ({"controller.epsilon": [float("nan")]}, ["not finite"]),
        ({"controller.epsilon": {"logspace": [1, 2]}}, ["logspace takes [start, stop, count]"]),
        ({}, ["at least one axis"]),
    ],
)
def test_bad_paths_and_values_name_the_axis_and_field(base, axes, needles):
    with pytest.raises(ConfigError) as e:
        Sweep(base, axes)
    for needle in needles:
        assert needle in str(e.value)


def test_zip_needs_equal_lengths(base):
    with pytest.raises(ConfigError, match="controller.epsilon has 2, controller.beta has 3"):
        Sweep(base, {"controller.epsilon": [0.01, 0.1], "controller.beta": [1.0, 2.0, 3.0]}, combine="zip")


def test_values_valid_alone_but_not_together_name_the_point(base):
    # reserve_cells <= max_cells: each value passes with the other axis at its base value
    axes = {
        "controller.networks.0.max_cells": [1048576, 50000],
        "controller.networks.0.reserve_cells": [4096, 100000],
    }
    with pytest.raises(
        ConfigError, match=r"point 3 \(controller.networks.0.max_cells = 50000, .*reserve_cells = 100000\)"
    ):
        Sweep(base, axes)


def test_sweep_file_errors(tmp_path):
    path = write_sweep_file(tmp_path, AXES_TOML, extra="combin = 'zip'")
    with pytest.raises(ConfigError, match=r"sweep.toml: unknown key 'combin'"):
        Sweep.from_toml(path)
    (tmp_path / "s2.toml").write_text('base = "nope.toml"\n[axes]\n"trials" = [1]\n', encoding="utf-8")
    with pytest.raises(ConfigError, match="no experiment file"):
        Sweep.from_toml(tmp_path / "s2.toml")
    (tmp_path / "s3.toml").write_text('preset = "E"\n[axes]\n"trials" = [1, 2]\n', encoding="utf-8")
    s = Sweep.from_toml(tmp_path / "s3.toml")
    assert s.name == "s3" and [p.config["trials"] for p in s.points] == [1, 2]
    (tmp_path / "s4.toml").write_text(
        'trials = 2\n[base]\nname = "inline"\n[axes]\n"controller.beta" = [1.0]\n'
    )
    assert Sweep.from_toml(tmp_path / "s4.toml").points[0].config["name"] == "inline"


def test_cli_dry_run_lists_points_and_runs_nothing(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = write_sweep_file(tmp_path, AXES_TOML)
    assert cli.main(["sweep", str(path), "--dry-run", "--trials", "4"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert "6 points" in out[0] and "4 trials" in out[0]
    assert out[1].split() == ["point", "key", "controller.epsilon", "controller.networks.*.layers"]
    assert [line.split()[2:] for line in out[2:]] == [
        [e, n] for e in ("0.001", "0.01", "0.1") for n in ("5", "10")
    ]
    assert not (tmp_path / "sweep-results").exists()


@pytest.mark.parametrize(
    "axes_toml, needle",
    [
        ('"controller.gain" = [1.0]\n', "axis 'controller.gain': controller has no field 'gain'"),
        ('"trial.period" = [0.001, -1.0]\n', "axis 'trial.period' = -1.0"),
        ('"controller.epsilon" = 0.1\n', "expected a list of values"),
    ],
)
def test_cli_errors_exit_2_with_one_line_before_running(tmp_path, capsys, axes_toml, needle):
    path = write_sweep_file(tmp_path, axes_toml)
    out = tmp_path / "out"
    assert cli.main(["sweep", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"cram: error: {path}: ") and needle in err, err
    assert not out.exists()


def test_cli_usage_errors(tmp_path, capsys):
    path = write_sweep_file(tmp_path, AXES_TOML)
    assert cli.main(["sweep", str(tmp_path / "missing.toml")]) == 2
    assert cli.main(["sweep", str(path), "--executor", "slurm"]) == 2
    assert cli.main(["sweep", str(path), "--address", "tcp://127.0.0.1:1", "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert "no such sweep file" in err and "invalid choice: 'slurm'" in err and "--address is for" in err


def test_sweep_help(capsys):
    assert cli.main(["sweep", "--help"]) == 0
    out = capsys.readouterr().out
    for option in ("--executor", "--jobs", "--address", "--dry-run", "--quiet", "--retry-failed", "--trials"):
        assert option in out
    assert cli.main(["plot-sweep", "--help"]) == 0
    assert "--by" in capsys.readouterr().out


@pytest.mark.hardening
def test_a_huge_axis_is_refused_before_any_value_is_made(base):
    from cram.sweeps.spec import MAX_POINTS

    with pytest.raises(cram.ConfigError, match="more than the"):
        Sweep(base, {"controller.epsilon": {"range": [0, 1_000_000]}})
    with pytest.raises(cram.ConfigError, match="more than the"):
        Sweep(base, {"controller.epsilon": {"linspace": [0.1, 1.0, 10**9]}})
    with pytest.raises(cram.ConfigError, match="points, more than"):
        Sweep(base, {"controller.epsilon": {"linspace": [0.01, 0.1, 200]}, "trials": list(range(1, 201))})
    assert MAX_POINTS >= 1000


@pytest.mark.hardening
@pytest.mark.parametrize(
    "axes",
    [
        {"controller.epsilon": [0.01, 0.1], "controller": "BASE"},
        {"arm.tip_masses.1": [1.0, 2.0], "arm.tip_masses.*": [0.5, 1.5]},
        {"controller.networks.*.layers": [5, 10], "controller.networks.0.layers": [7, 8]},
    ],
)
def test_overlapping_axes_are_refused_naming_both(base, axes):
    axes = {k: [base["controller"]] if v == "BASE" else v for k, v in axes.items()}
    with pytest.raises(cram.ConfigError, match="overlap") as e:
        Sweep(base, axes)
    first, second = list(axes)
    assert repr(first) in str(e.value) and repr(second) in str(e.value)


@pytest.mark.hardening
def test_zipped_axes_may_repeat_values_but_not_points(base):
    s = Sweep(base, {"controller.epsilon": [0.01, 0.01, 0.1], "controller.beta": [0.5, 1, 1]}, combine="zip")
    assert [p.values for p in s.points] == [(0.01, 0.5), (0.01, 1), (0.1, 1)]
    assert len({p.key for p in s.points}) == 3
    with pytest.raises(cram.ConfigError, match="the same"):
        Sweep(base, {"controller.epsilon": [0.01, 0.01], "controller.beta": [1, 1]}, combine="zip")
    with pytest.raises(cram.ConfigError, match="listed twice"):
        Sweep(base, {"controller.epsilon": [0.01, 0.01]})


@pytest.mark.hardening
def test_a_logspace_past_the_floats_names_its_axis(base):
    with pytest.raises(cram.ConfigError, match="'controller.epsilon'.*logspace"):
        Sweep(base, {"controller.epsilon": {"logspace": [0, 400, 3]}})
