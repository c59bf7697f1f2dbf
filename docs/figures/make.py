"""Make the figures of the documentation (docs/figures/*.png).

    python docs/figures/make.py           # the home page's learning curves
    python docs/figures/make.py joints    # the joint-space figures of docs/api/plots.md

The learning curves of every experiment of `cram reproduce` on its defaults (schemes A–F and
the two baselines, 100 trials each), drawn by `cram.plot.learning_curve` as `cram reproduce`
draws them: a few minutes on two cores. With ``joints``: the experiments of
examples/three-joints.toml (a three-link arm, a joint-space move), drawn by
`cram.plot.joint_time` and `cram.plot.torques` as `cram run` draws them: seconds.
"""

from __future__ import annotations

import sys
from pathlib import Path

import cram
from cram import plot

HERE = Path(__file__).resolve().parent
EXAMPLES = HERE.parent.parent / "examples"


def main() -> None:
    results = cram.run_experiments(cram.paper_configs(), jobs=2, keep=())
    figure = plot.learning_curve(results)
    figure.savefig(HERE / "learning-curve.png", dpi=90)


def joints() -> None:
    configs = cram.load_configs(EXAMPLES / "three-joints.toml")
    results = cram.run_experiments(configs, jobs=2, keep=(-1,))
    plot.joint_time(results, -1).savefig(HERE / "three-joints-angles.png", dpi=90)
    plot.torques(results, -1).savefig(HERE / "three-joints-torques.png", dpi=90)


if __name__ == "__main__":
    if sys.argv[1:] == ["joints"]:
        joints()
    else:
        main()
