"""The Gymnasium environment (cram.envs): the checker passes, seeded resets repeat, episodes
end as documented, and the scheme-E controller runs as its policy. Runs where gymnasium is
installed (the `gym` extra)."""

from __future__ import annotations

import numpy as np
import pytest

import cram

gymnasium = pytest.importorskip("gymnasium")


import pytest  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402

import cram.envs  # noqa: E402


def short_env(**kwargs) -> cram.envs.ElasticArmCatchEnv:
    return cram.envs.ElasticArmCatchEnv(
        trajectory=cram.CatchingTask.paper(stop_y=0.1, hold_time=0.3), **kwargs
    )


def test_check_env_passes():
    check_env(short_env(), skip_render_check=True)


def test_registered_and_made():
    env = gymnasium.make(cram.envs.ENV_ID)
    obs, info = env.reset(seed=3)
    assert obs.shape == (14,) and info["time"] == 0.0
    env.close()


def test_seeded_resets_are_deterministic():
    def rollout(seed: int) -> np.ndarray:
        env = short_env()
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        out = [obs]
        for _ in range(50):
            obs, *_ = env.step(env.action_space.sample())
            out.append(obs)
        return np.array(out)

    np.testing.assert_array_equal(rollout(7), rollout(7))
    assert not np.array_equal(rollout(7)[0], rollout(8)[0])


def test_episode_truncates_at_the_end_of_the_task_with_scheme_e_as_policy():
    # The short task's stop is abrupter than the paper's: its peak torque needs a higher limit
    # (a power of two too, so that scaling the action back is exact).
    env = short_env(initial_noise=0.0, torque_limit=256.0)
    ctl = cram.Neuroadaptive.paper("E").build(env.trajectory, period=env.period, arm=env.arm)
    obs, info = env.reset(seed=0)
    ctl.reset()
    rewards, steps = [], 0
    while True:
        u = ctl.step(info["time"], obs[:8], obs[8:])
        assert np.all(np.abs(u) < env.torque_limit)
        obs, reward, terminated, truncated, info = env.step(u / env.torque_limit)
        rewards.append(reward)
        steps += 1
        if terminated or truncated:
            break
    assert truncated and not terminated and steps == env.steps
    # Without noise the plant is cram's own: the same trial as the controller's own loop.
    own = cram.Learner(env.arm, env.trajectory, cram.Neuroadaptive.paper("E")).run(1, keep=())
    assert ctl.metrics()["rms_tip_error"] == own.rms_tip_error[0]
    assert all(r <= 0 for r in rewards)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2))


def test_divergence_terminates():
    env = short_env(max_joint_error=0.01)
    env.reset(seed=0)
    for _ in range(env.steps):
        _, _, terminated, truncated, _ = env.step(np.ones(2, dtype=np.float32))
        if terminated:
            break
    assert terminated and not truncated


def test_bad_parameters_are_named():
    with pytest.raises(ValueError, match="torque_limit"):
        short_env(torque_limit=0.0)


def test_env_counts_the_periods_of_a_task_as_the_learner_does():
    """A task of 2.5 control periods: the core rounds the half up (3 periods), Python's
    ``round`` would give 2; the env counts as the core does."""
    n = 6
    theta = np.tile([0.1, 0.2], (n, 1))
    zeros = np.zeros((n, 2))
    task = cram.SampledTrajectory(0.5e-3, theta, zeros, zeros)
    assert task.duration == pytest.approx(2.5e-3)
    env = cram.envs.ElasticArmCatchEnv(trajectory=task, period=1e-3)
    ctl = cram.Neuroadaptive.paper("E").build(task, period=1e-3)
    assert ctl.steps == 3
    assert env.steps == ctl.steps


@pytest.mark.hardening
def test_the_env_refuses_what_it_cannot_run():
    gymnasium = pytest.importorskip("gymnasium")
    from cram.envs import ENV_ID, ElasticArmCatchEnv

    with pytest.raises(ValueError, match="render"):
        gymnasium.make(ENV_ID, render_mode="human")
    with pytest.raises(TypeError, match="ElasticArm"):
        ElasticArmCatchEnv(arm=cram.RigidArm.paper())
    with pytest.raises(ValueError, match="period"):
        ElasticArmCatchEnv(period=1e-7)  # 5.5e7 periods: refused before anything is allocated
    env = ElasticArmCatchEnv()
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0.0]))
    obs2, reward, terminated, truncated, _ = env.step(np.zeros(2))  # the NaN changed nothing
    assert np.isfinite(reward) and not terminated and not truncated
    # a diverged episode is over: the next step is an error, not a NaN reward
    while not terminated:
        _, reward, terminated, truncated, _ = env.step(np.ones(2))
        assert np.isfinite(reward) and not truncated
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2))
