"""The paper's elastic arm built in MuJoCo, driven by the cram controller.

    pip install '.[mujoco]' && python examples/mujoco_arm.py [--trials 3] [--scheme E]

The arm is `cram.mujoco.MujocoArm`, written in MJCF from `cram.ElasticArm.paper()`'s
parameters: two link hinges in the horizontal plane, two rotor hinges (Spong's assumption: a
rotor's kinetic energy is that of its own spin), each rotor coupled to its link by a fixed
tendon `θ_i − φ_i` with the joint's stiffness and damping. MuJoCo integrates it with its RK4 at
h = 1 ms, one `mj_step` per control period, the torque held over the step (applied to the rotor
hinges). Once per period the controller reads the measured state `(θ, θ̇, φ, φ̇)` from MuJoCo
and returns the torque; it learns as it goes, and its `metrics()` are those of the trial.

MuJoCo's model and cram's agree: 500 open-loop steps match cram's RK4 to 1e-9 rad, and trial
1's RMS tip error agrees with cram's own loop (`cram.Learner`) to 2e-15 relative under scheme C
and 8e-15 under F, as measured; `tests/test_mujoco.py` checks 1e-12. Under scheme E the two
differ by about 1e-6: E's robust term amplifies the last-bit differences of the two integrators
(the scheme is chaotic), so its agreement measures the scheme, not the model.
"""

from __future__ import annotations

import argparse
from typing import Any

import cram
from cram.mujoco import MujocoArm


def run(ctl: cram.Controller, arm: MujocoArm, trials: int) -> list[dict[str, Any]]:
    """`trials` trials of `ctl` on the MuJoCo arm; the metrics of each."""
    out = []
    for _ in range(trials):
        ctl.reset()
        arm.reset(ctl.initial_state())
        for k in range(ctl.steps):
            u = ctl.step(k * ctl.period, arm.state())
            arm.step(u)
        out.append(ctl.metrics())
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description="The cram controller on the arm built in MuJoCo")
    parser.add_argument("--trials", type=int, default=3)
    parser.add_argument("--scheme", default="E")
    parser.add_argument("--period", type=float, default=1e-3)
    args = parser.parse_args()

    plant = cram.ElasticArm.paper()
    task = cram.CatchingTask.paper()
    config = cram.Neuroadaptive.paper(args.scheme)
    ctl = config.build(task, period=args.period, arm=plant)
    mujoco_metrics = run(ctl, MujocoArm(plant.params(), args.period), args.trials)
    own = cram.Learner(plant, task, config, trial={"period": args.period}).run(args.trials, keep=())
    print(f"scheme {args.scheme}, {ctl.steps} periods a trial: RMS tip error, m")
    print("trial       MuJoCo           cram        relative difference")
    for k, m in enumerate(mujoco_metrics, start=1):
        theirs, ours = m["rms_tip_error"], float(own.rms_tip_error[k - 1])
        print(f"{k:5d}  {theirs:.9e}  {ours:.9e}  {abs(theirs - ours) / ours:.2e}")


if __name__ == "__main__":
    main()
