"""The MPPI expert: settings, a smoke run on door, and (slow) that it opens the door."""

from __future__ import annotations

import numpy as np
import pytest

from dtail.envs import make_env
from dtail.experts import MPPIConfig, collect_demos, mpc_expert, mpc_settings


def test_smoke_door_tiny_budget() -> None:
    expert = mpc_expert("door", seed=0, horizon=3, n_samples=4)
    env = make_env("door", seed=0)
    obs, _ = env.reset(seed=0)
    with pytest.raises(RuntimeError, match="attach"):
        expert.predict(obs)
    expert.attach(env)
    data = env.unwrapped.data
    for _ in range(3):
        qpos = data.qpos.copy()
        action, state = expert.predict(obs)
        np.testing.assert_array_equal(data.qpos, qpos)  # planning leaves the env untouched
        assert action.shape == (28,) and action.dtype == np.float32 and state is None
        assert np.all(np.abs(action) <= 1.0) and np.all(np.isfinite(action))
        assert env.action_space.contains(action)
        obs, *_ = env.step(action)
    assert expert.plan_seconds > 0


def test_seeded_and_reproducible() -> None:
    def actions(seed: int) -> np.ndarray:
        expert = mpc_expert("hammer", seed=seed, horizon=2, n_samples=3)
        env = make_env("hammer", seed=0)
        obs, _ = env.reset(seed=1)
        expert.attach(env)
        return expert.predict(obs)[0]

    np.testing.assert_array_equal(actions(0), actions(0))
    assert not np.array_equal(actions(0), actions(1))


def test_settings_and_errors() -> None:
    assert mpc_settings("hammer-mass1") == mpc_settings("hammer")
    assert mpc_settings("door", n_samples=8).n_samples == 8
    with pytest.raises(ValueError, match="no MPC expert for 'pendulum'"):
        mpc_settings("pendulum")
    with pytest.raises(ValueError, match="unknown MPC setting"):
        mpc_settings("door", samples=3)
    with pytest.raises(ValueError, match="n_samples"):
        MPPIConfig(n_samples=1)
    with pytest.raises(ValueError, match="reward"):
        MPPIConfig(reward="sparse")
    with pytest.raises(ValueError, match="unknown weight"):
        mpc_expert("door", seed=0, reward_weights={"nope": 1.0})


@pytest.mark.slow
def test_mpc_opens_the_door() -> None:
    demos = collect_demos(
        mpc_expert("door", seed=0), "door", n=1, seed=100, max_attempts=2, progress=False
    )
    assert demos[0].success and demos.expert == "mpc"
