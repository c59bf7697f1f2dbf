"""The scheme-E controller as the policy of the Gymnasium catching environment.

    pip install '.[gym]' && python examples/gym_scheme_e.py [--episodes 3] [--seed 0]

Each episode is one trial: the controller reads the observation (measured state, then the
desired sample) and returns the torque, which the environment takes as a fraction of its
torque limit. The controller keeps learning across episodes; each episode starts from its own
perturbed rest state (seeded), so the return need not rise from one episode to the next.
"""

from __future__ import annotations

import argparse

import gymnasium
import numpy as np

import cram
import cram.envs  # noqa: F401  (registers cram/ElasticArmCatch-v0)


def episode(env: gymnasium.Env, ctl: cram.Controller, seed: int) -> tuple[float, float, int]:
    """One episode with `ctl` as the policy: (return, RMS tip error in m, steps)."""
    limit = env.unwrapped.torque_limit  # type: ignore[attr-defined]
    obs, info = env.reset(seed=seed)
    ctl.reset()
    total, steps, done = 0.0, 0, False
    while not done:
        u = ctl.step(info["time"], obs[:8], obs[8:])
        obs, reward, terminated, truncated, info = env.step((u / limit).astype(np.float32))
        total += float(reward)
        steps += 1
        done = terminated or truncated
    return total, float(ctl.metrics()["rms_tip_error"]), steps


def main() -> None:
    parser = argparse.ArgumentParser(description="Scheme E as a Gymnasium policy")
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    env = gymnasium.make(cram.envs.ENV_ID)
    base = env.unwrapped
    ctl = cram.Neuroadaptive.paper("E").build(base.trajectory, period=base.period, arm=base.arm)  # type: ignore[attr-defined]
    for k in range(args.episodes):
        ret, rms, steps = episode(env, ctl, args.seed + k)
        print(f"episode {k + 1}: return {ret:.6f} over {steps} steps, RMS tip error {rms:.3e} m")


if __name__ == "__main__":
    main()
