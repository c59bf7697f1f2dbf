"""Make the figures of the documentation's home page (docs/figures/*.png).

    python docs/figures/make.py

The learning curves of every experiment of `cram reproduce` on its defaults (schemes A–F and
the two baselines, 100 trials each), drawn by `cram.plot.learning_curve` as `cram reproduce`
draws them. A few minutes on two cores.
"""

from __future__ import annotations

from pathlib import Path

import cram
from cram import plot

HERE = Path(__file__).resolve().parent


def main() -> None:
    results = cram.run_experiments(cram.paper_configs(), jobs=2, keep=())
    figure = plot.learning_curve(results)
    figure.savefig(HERE / "learning-curve.png", dpi=90)


if __name__ == "__main__":
    main()
