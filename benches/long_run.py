"""Long run of scheme E: weights, stored cells and process memory over N trials.

    python benches/long_run.py --trials 2000

Prints the weight norm, stored cells and resident memory every 100 trials, and the mean RMS
tip error of each block of 100 trials (a learning curve that drifts upward would show here).
"""

from __future__ import annotations

import argparse
import resource
import time

import numpy as np

import cram


def rss_mib() -> float:
    with open("/proc/self/status", encoding="ascii") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--trials", type=int, default=2000)
    parser.add_argument("--scheme", default="E")
    args = parser.parse_args()
    learner = cram.Learner(controller=cram.Neuroadaptive.paper(args.scheme))
    start = time.perf_counter()
    block = 100
    print(f"{'trials':>6} {'mean rms [mm]':>13} {'max rms [mm]':>12} {'|w|':>8} {'cells':>6} {'RSS [MiB]':>9}")
    for done in range(block, args.trials + 1, block):
        result = learner.run(block, keep=())
        recent = result.rms_tip_error[-block:] * 1e3
        print(
            f"{done:6d} {recent.mean():13.4f} {recent.max():12.4f} {learner.weight_norm:8.2f} "
            f"{learner.stored_cells:6d} {rss_mib():9.1f}",
            flush=True,
        )
        if result.diverged:
            print("diverged:", [m for m in result.messages if m][:1])
            break
    result = learner.results()
    print(f"{result.trials} trials in {time.perf_counter() - start:.1f} s; "
          f"peak weight norm {np.max(result.weight_norm):.2f}, peak cells {np.max(result.stored_cells)}")


if __name__ == "__main__":
    main()
