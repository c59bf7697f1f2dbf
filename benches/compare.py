"""cram against the peers a Python user would reach for, measured in one process: plain NumPy,
a Numba port of the same scheme-E step, and MuJoCo for the plant.

    pip install '.[bench]' && python benches/compare.py [--quick]

1. The plant: Spong's elastic-joint two-link arm (Table I) with RK4 at h = 1 ms.
   - cram: `ElasticArm.simulate` (the whole run in Rust);
   - NumPy: `np_derivative` / `np_rk4` in `benches/ports.py`, a readable transcription of
     `crates/cram-core/src/plant/elastic.rs` and `plant/chain.rs`;
   - MuJoCo: link hinges and rotor hinges coupled by fixed tendons with the joint stiffness
     and damping (`cram.mujoco`), `integrator="RK4"`, stepped from Python and by `rollout`.
   NumPy and MuJoCo must agree with cram on a 2 s open-loop run to 1e-9 (max over every state
   component and step) before any time is compared.
2. The scheme-E control step (controller plus plant): cram's whole paper trial (7.5 s) divided
   by its steps, against `NpSchemeE` (`benches/ports.py`), a readable NumPy transcription of
   `controller/elastic.rs` and `network/` (5 CRAM evaluations, 5 updates, one RK4 step), and
   against its Numba port (`numba_closed_loop`), which must agree with the NumPy one to 1e-9
   before it is timed.
3. The plant of a real robot: the Franka Panda of `example-robot-data` (7 joints, spatial chain
   from its URDF) with an elastic transmission per joint, RK4 at h = 1 ms:
   - cram: `cram.robots.UrdfArm.simulate` (CRBA, RNEA and a Cholesky solve in Rust);
   - MuJoCo: the same URDF compiled by MuJoCo with a rotor hinge and a spring tendon per joint
     (`cram.mujoco.MujocoArm.from_urdf`), `mj_step` from Python and `rollout`;
   - Pinocchio: its ABA for the link accelerations inside an RK4 written in Python (the way a
     Python user would integrate Pinocchio's dynamics).
   Both must agree with cram on a 2 s open-loop run to 1e-9 relative before they are timed.
Every ratio is measured in this run. A peer that is not installed is skipped.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np
from compare_panda import median_time, panda_section
from ports import H, np_closed_loop, np_simulate, numba_closed_loop

import cram
from cram.mujoco import MujocoArm


def mj_run(mj: MujocoArm, torques: np.ndarray) -> None:
    """Timing loop over the MuJoCo arm: mj_step only (state read-out left out)."""
    step = mj._mj.mj_step
    f, d2, d3, m, d = mj.data.qfrc_applied, mj.dof[2], mj.dof[3], mj.model, mj.data
    for u0, u1 in torques:
        f[d2] = u0
        f[d3] = u1
        step(m, d)


# --------------------------------------------------------------------------------------------


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    args = ap.parse_args()
    reps = 3 if args.quick else 7

    arm = cram.ElasticArm()
    steps = 2000  # 2 s at 1 ms
    t = np.arange(steps) * H
    torques = np.stack([1.5 * np.sin(3 * t) + 0.5, 0.8 * np.cos(2 * t)], axis=1)
    x0 = np.array([0.1, 1.2, 0.0, 0.0, 0.1, 1.2, 0.0, 0.0])

    ref = np.asarray(arm.simulate(x0, torques, H))
    npy = np_simulate(x0, torques)
    err_np = float(np.abs(npy - ref).max())
    print(f"plant, 2 s open loop: |NumPy - cram| max = {err_np:.2e}")
    if not err_np <= 1e-9:
        print("NumPy plant disagrees with cram: no timing", file=sys.stderr)
        return 1

    mj = None
    try:
        import mujoco

        mj = MujocoArm(arm.params(), H)
        err_mj = float(np.abs(mj.simulate(x0, torques) - ref).max())
        print(f"plant, 2 s open loop: |MuJoCo {mujoco.__version__} - cram| max = {err_mj:.2e}")
        if not err_mj <= 1e-9:
            print("MuJoCo plant disagrees with cram: MuJoCo not timed", file=sys.stderr)
            mj = None
    except ImportError as e:
        print(f"MuJoCo not available ({e}): skipped")

    # Plant step.
    t_cram = median_time(lambda: arm.simulate(x0, torques, H), reps * 5) / steps
    t_np = median_time(lambda: np_simulate(x0, torques), reps) / steps
    print()
    print(f"plant RK4 step (h = 1 ms), medians of {reps}+ runs of {steps} steps")
    print(f"  cram ElasticArm.simulate     {t_cram * 1e9:10.1f} ns/step")
    print(f"  NumPy                        {t_np * 1e9:10.1f} ns/step   ({t_np / t_cram:8.1f} x cram)")
    if mj is not None:

        def run_mj():
            mj.reset(x0)
            mj_run(mj, torques)

        t_mj = median_time(run_mj, reps) / steps
        print(f"  MuJoCo mj_step (Python loop) {t_mj * 1e9:10.1f} ns/step   ({t_mj / t_cram:8.1f} x cram)")
        try:
            from mujoco import rollout

            state0 = np.empty(mujoco.mj_stateSize(mj.model, mujoco.mjtState.mjSTATE_FULLPHYSICS))
            mj.reset(x0)
            mujoco.mj_getState(mj.model, mj.data, state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
            qfrc = np.zeros((steps, mj.model.nv))
            qfrc[:, mj.dof[2]], qfrc[:, mj.dof[3]] = torques[:, 0], torques[:, 1]
            spec = mujoco.mjtState.mjSTATE_QFRC_APPLIED

            def run_rollout():
                rollout.rollout(mj.model, mj.data, state0, qfrc, control_spec=spec)

            run_rollout()
            t_ro = median_time(run_rollout, reps) / steps
            print(
                f"  MuJoCo rollout (C++ loop)    {t_ro * 1e9:10.1f} ns/step   ({t_ro / t_cram:8.1f} x cram)"
            )
        except (ImportError, AttributeError, TypeError) as e:
            print(f"  MuJoCo rollout unavailable ({e})")

    # Control step: cram's whole trial / steps; NumPy closed loop.
    learner = cram.ExperimentConfig.paper("E").learner()
    learner.run_trial()  # first trial creates the cells
    trial_steps = learner.run_trial()[0]["steps"]
    t_trial = median_time(learner.run_trial, reps) / trial_steps
    np_steps = 300 if args.quick else 1000
    np_times = [np_closed_loop(np_steps) for _ in range(max(1, reps // 2))]
    t_npc = statistics.median(tt for tt, _, _ in np_times)
    print()
    print("scheme-E control step (5 CRAM evaluations, 5 updates, RK4), controller + plant")
    print(f"  cram paper trial / steps     {t_trial * 1e9:10.1f} ns/step   ({trial_steps} steps a trial)")
    print(f"  NumPy closed loop            {t_npc * 1e9:10.1f} ns/step   ({t_npc / t_trial:8.1f} x cram)")
    print(f"  (NumPy loop tracking error after {np_steps} steps: {np_times[0][1]:.2e} rad)")
    status = numba_section(learner, trial_steps, np_steps, np_times, reps)
    panda_section(reps)
    return status


def numba_section(learner, trial_steps: int, np_steps: int, np_times, reps: int) -> int:
    """The Numba port of the scheme-E step, timed against cram's trial in alternating rounds."""
    nb_run = numba_closed_loop()
    if nb_run is None:
        print("  Numba not available: skipped")
        return 0
    nb_run(10)  # compiles
    x_nb, _ = nb_run(np_steps)
    err_nb = float(np.abs(x_nb - np_times[0][2]).max())
    print(f"  |Numba - NumPy| final state after {np_steps} steps: {err_nb:.2e}")
    if not err_nb <= 1e-9:
        print("Numba port disagrees with the NumPy one: Numba not timed", file=sys.stderr)
        return 1
    # cram and Numba alternate, one trial's worth of steps each, so a slow phase of the machine
    # hits both alike: the ratio of each round, and their median.
    ratios, nb_times = [], []
    for _ in range(3 * reps):
        t0 = time.perf_counter()
        learner.run_trial()
        t1 = time.perf_counter()
        nb_run(trial_steps)
        t2 = time.perf_counter()
        nb_times.append((t2 - t1) / trial_steps)
        ratios.append((t2 - t1) / (t1 - t0))
    t_nb = statistics.median(nb_times)
    spread = f"rounds {min(ratios):.1f}-{max(ratios):.1f}"
    ratio = statistics.median(ratios)
    print(
        f"  Numba {nb_run.version:8} closed loop {t_nb * 1e9:10.1f} ns/step   ({ratio:8.1f} x cram, {spread})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
