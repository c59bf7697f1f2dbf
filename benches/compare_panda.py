"""Section 3 of `benches/compare.py`: the Franka Panda's plant (7 elastic joints, the spatial
chain from `example-robot-data`'s URDF) in cram against MuJoCo's `mj_step` and `rollout` on the
same URDF, and an RK4 of Pinocchio's ABA driven from Python, as same-run ratios.

    python benches/compare_panda.py [--quick]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np

from cram.mujoco import MujocoArm

H = 1e-3


def median_time(f, repeats: int) -> float:
    """Median wall time of `f()` over `repeats` calls, in seconds."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


# Assumed harmonic-drive values for the Panda's elastic joints (the same as docs/arms.md).
PANDA_STIFFNESS, PANDA_MOTOR_INERTIA, PANDA_DAMPING = 1.0e4, 0.5, 2.0


def panda_section(reps: int) -> None:
    """The Panda's plant step: cram against MuJoCo's mj_step and an RK4 of Pinocchio's ABA."""
    print()
    try:
        from cram.robots import UrdfArm, example_robot

        path = example_robot("panda")
    except (ImportError, FileNotFoundError) as e:
        print(f"Panda: example-robot-data not available ({e}): skipped")
        return
    arm = UrdfArm.from_urdf(
        path, stiffness=PANDA_STIFFNESS, motor_inertia=PANDA_MOTOR_INERTIA, damping=PANDA_DAMPING
    )
    n, steps = arm.joints, 2000
    rng = np.random.default_rng(3)
    torques = 5.0 * np.sin(np.outer(np.arange(steps) * H, rng.uniform(1, 4, n)) + rng.uniform(0, 6, n))
    x0 = np.concatenate([rng.uniform(-1, 1, n), np.zeros(n), np.zeros(n), np.zeros(n)])
    x0[2 * n : 3 * n] = x0[:n]
    ref = np.asarray(arm.simulate(x0, torques, H))

    def rel(states: np.ndarray) -> float:
        return float((np.linalg.norm(states - ref, axis=1) / np.linalg.norm(ref, axis=1)).max())

    t_cram = median_time(lambda: arm.simulate(x0, torques, H), reps * 3) / steps
    rows = [("cram UrdfArm.simulate", t_cram)]
    try:
        import mujoco

        mj = MujocoArm.from_urdf(
            path, arm.joint_names, PANDA_STIFFNESS, PANDA_MOTOR_INERTIA, PANDA_DAMPING, period=H
        )
        err = rel(mj.simulate(x0, torques))
        print(f"Panda, 2 s open loop: |MuJoCo {mujoco.__version__} - cram| / |cram| max = {err:.2e}")
        if err <= 1e-9:
            rotors, f, step, m, d = mj.dof[n:], mj.data.qfrc_applied, mujoco.mj_step, mj.model, mj.data

            def run_mj():
                mj.reset(x0)
                for u in torques:
                    f[rotors] = u
                    step(m, d)

            rows.append(("MuJoCo mj_step (Python loop)", median_time(run_mj, reps) / steps))
            from mujoco import rollout

            state0 = np.empty(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS))
            mj.reset(x0)
            mujoco.mj_getState(m, d, state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
            qfrc = np.zeros((steps, m.nv))
            qfrc[:, rotors] = torques
            spec = mujoco.mjtState.mjSTATE_QFRC_APPLIED

            def run_rollout():
                rollout.rollout(m, d, state0, qfrc, control_spec=spec)

            run_rollout()
            rows.append(("MuJoCo rollout (C++ loop)", median_time(run_rollout, reps) / steps))
        else:
            print("MuJoCo's Panda disagrees with cram: not timed", file=sys.stderr)
    except (ImportError, AttributeError, TypeError) as e:
        print(f"Panda: MuJoCo not available ({e}): skipped")
    try:
        import pinocchio as pin

        model = pin.buildModelFromUrdf(str(path))
        locked = [
            model.getJointId(model.names[i])
            for i in range(1, model.njoints)
            if model.names[i] not in arm.joint_names
        ]
        model = pin.buildReducedModel(model, locked, pin.neutral(model))
        data = model.createData()
        k, inv_j, dmp = PANDA_STIFFNESS, 1.0 / PANDA_MOTOR_INERTIA, PANDA_DAMPING

        def pin_deriv(x: np.ndarray, u: np.ndarray) -> np.ndarray:
            q, qd, phi, phid = x[:n], x[n : 2 * n], x[2 * n : 3 * n], x[3 * n :]
            spring = k * (q - phi) + dmp * (qd - phid)
            qdd = pin.aba(model, data, q, qd, -spring)
            return np.concatenate([qd, qdd, phid, (u + spring) * inv_j])

        def pin_simulate() -> np.ndarray:
            out = np.empty((steps + 1, 4 * n))
            out[0] = x = x0
            for i, u in enumerate(torques):
                k1 = pin_deriv(x, u)
                k2 = pin_deriv(x + 0.5 * H * k1, u)
                k3 = pin_deriv(x + 0.5 * H * k2, u)
                k4 = pin_deriv(x + H * k3, u)
                x = x + H / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
                out[i + 1] = x
            return out

        err = rel(pin_simulate())
        print(
            f"Panda, 2 s open loop: |Pinocchio {pin.__version__} ABA + RK4 - cram| / |cram| max = {err:.2e}"
        )
        if err <= 1e-9:
            rows.append(("Pinocchio ABA + RK4 (Python)", median_time(pin_simulate, reps) / steps))
        else:
            print("Pinocchio's Panda disagrees with cram: not timed", file=sys.stderr)
    except ImportError as e:
        print(f"Panda: Pinocchio not available ({e}): skipped")
    print(f"Panda plant RK4 step (7 elastic joints, h = 1 ms), medians of {reps}+ runs of {steps} steps")
    for label, t in rows:
        ratio = "" if label.startswith("cram") else f"   ({t / t_cram:8.1f} x cram)"
        print(f"  {label:28} {t * 1e9:10.1f} ns/step{ratio}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    panda_section(3 if ap.parse_args().quick else 7)
