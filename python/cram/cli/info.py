"""``cram config`` (a preset's TOML) and ``cram info`` (version, the arm's modes, the docs)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from .. import _cram
from ._common import count_option

#: Preset names (`cram config NAME`) and the schemes' labels, both defined in the core.
PRESETS: tuple[str, ...] = tuple(_cram.PRESETS)
SCHEMES: tuple[str, ...] = tuple(_cram.SCHEMES)
#: Former preset names, still read for one release (the core warns when one is used).
RENAMED: dict[str, str] = dict(_cram.RENAMED_PRESETS)


def _preset(text: str) -> str:
    upper = text.strip().upper()
    if upper in SCHEMES:
        return upper
    lower = text.strip().lower().replace("-", "_")
    if lower in PRESETS or lower in RENAMED:
        return lower
    raise argparse.ArgumentTypeError(f"unknown preset {text!r}: expected one of {', '.join(PRESETS)}")


def add_parsers(sub: Any) -> None:
    """Add ``config`` and ``info`` to the ``cram`` command's subparsers."""
    p = sub.add_parser(
        "config",
        help="print the TOML config of a preset experiment, to start a config file from",
        description="Print the complete TOML config of a preset experiment (every field filled in): "
        "`cram config C > mine.toml`, edit it, then `cram run mine.toml`.",
    )
    p.add_argument(
        "preset",
        metavar="PRESET",
        nargs="?",
        type=_preset,
        default="E",
        help="A, B, C, D or E (the paper's schemes on the elastic arm), F (ours: smooth torques), "
        "model_based, motor_pd (baselines), "
        "rigid_neuroadaptive (the neuroadaptive controller of Section 2 on the rigid arm) or joint_pd "
        "(default: E)",
    )
    count_option(
        p,
        "--trials",
        "N",
        None,
        "number of trials to put in the config (default: the preset's, 100)",
    )

    sub.add_parser(
        "info",
        help="print the version, the arm's elastic modes and where the documentation is",
        description="Print cram's version, the elastic modes of the paper's arm (Table I) linearised at "
        "θ = 0, and where the documentation is.",
    )


def cmd_config(args: argparse.Namespace) -> int:
    from ..config_file import commented_toml
    from ..experiment import ExperimentConfig

    overrides = {} if args.trials is None else {"trials": args.trials}
    sys.stdout.write(commented_toml(ExperimentConfig.paper(args.preset, **overrides).to_dict()))
    return 0


def cmd_info(args: argparse.Namespace) -> int:
    import cram

    print(f"cram {cram.__version__}")
    print(f"package: {Path(cram.__file__).resolve().parent}")
    freqs, zetas = cram.ElasticArm.paper().modes([0.0, 0.0])
    print("elastic modes of the paper's arm (Table I) linearised at θ = (0, 0):")
    for i, (f, z) in enumerate(zip(freqs, zetas), start=1):
        print(f"  mode {i}: {float(f):.4f} Hz, damping ratio {float(z):.4g}")
    print("documentation:")
    print("  python: help(cram), help(cram.Learner), help(cram.ExperimentConfig)")
    print("  command line: cram --help, cram COMMAND --help")
    root = Path(cram.__file__).resolve().parents[2]
    for name in ("README.md", "docs"):
        if (root / name).exists():
            print(f"  {root / name}")
    print("  in the source repository: README.md, docs/ and the paper reproduced (Macnab & D'Eleuterio)")
    return 0


COMMANDS = {"config": cmd_config, "info": cmd_info}
