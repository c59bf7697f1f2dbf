"""ns per control period of a loop driven from Python (`ctl.step` + `arm.step`) beside the
built-in trial loop (the whole trial in Rust), both scheme E on the paper's catching task at
h = 1 ms. Medians of repeated trials, measured in one process.

    python benches/python_loop.py [--repeats 7] [--scheme E]
"""

from __future__ import annotations

import argparse
import statistics
import time

import cram


def python_trial(ctl: cram.Controller, arm: cram.ElasticArm) -> None:
    ctl.reset()
    x = ctl.initial_state()
    h = ctl.period
    step, advance = ctl.step, arm.step
    for k in range(ctl.steps):
        x = advance(x, step(k * h, x), h)


def controller_only(ctl: cram.Controller, x) -> None:
    ctl.reset()
    h = ctl.period
    step = ctl.step
    for k in range(ctl.steps):
        step(k * h, x)


def plant_only(arm: cram.ElasticArm, x, u, steps: int, h: float) -> None:
    advance = arm.step
    for _ in range(steps):
        advance(x, u, h)


def median_ns(f, repeats: int, steps: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter_ns()
        f()
        times.append((time.perf_counter_ns() - t0) / steps)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7, help="trials timed per loop (median)")
    parser.add_argument("--scheme", default="E")
    args = parser.parse_args()

    task = cram.CatchingTask.paper()
    arm = cram.ElasticArm.paper()
    config = cram.Neuroadaptive.paper(args.scheme)
    ctl = config.build(task, period=1e-3)
    learner = cram.Learner(arm, task, config)
    steps = ctl.steps
    x0 = ctl.initial_state()
    # Warm-up: both learn the cells the task needs, so every timed trial is a later trial.
    learner.run_trial()
    python_trial(ctl, arm)

    built_in = median_ns(learner.run_trial, args.repeats, steps)
    loop = median_ns(lambda: python_trial(ctl, arm), args.repeats, steps)
    ctl_only = median_ns(lambda: controller_only(ctl, x0), args.repeats, steps)
    u = ctl.evaluate(0.0, x0)
    plant = median_ns(lambda: plant_only(arm, x0, u, steps, 1e-3), args.repeats, steps)
    print(f"scheme {args.scheme}, {steps} periods a trial, median of {args.repeats} trials (ns per period):")
    print(f"  built-in trial loop (Rust)          {built_in:8.0f}")
    print(f"  Python loop: ctl.step + arm.step    {loop:8.0f}   ({loop / built_in:.2f}x the built-in)")
    print(f"    ctl.step alone                    {ctl_only:8.0f}")
    print(f"    arm.step alone                    {plant:8.0f}")


if __name__ == "__main__":
    main()
