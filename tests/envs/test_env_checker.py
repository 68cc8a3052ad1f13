"""Every registered env as returned by make_env passes gymnasium's check_env."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import dtail.envs as envs


@pytest.mark.parametrize(
    "name",
    [
        "pendulum",
        "cartpole",
        "cartpole-continuous",
        "acrobot",
        "window-open",
        "window-close",
        "door",
        "hammer",
    ],
)
def test_check_env(name: str) -> None:
    env = envs.make_env(name, seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # wrapped env, infinite Box bounds: advice, not errors
        check_env(env, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("name", ["drawer-open", "reach", "mw-hammer"])
def test_other_metaworld_tasks_smoke(name: str) -> None:
    env = envs.make_env(name, seed=1)
    obs, _ = env.reset()
    assert obs.shape == (39,) and obs in env.observation_space
    assert env.action_space.shape == (4,)
    for _ in range(5):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert obs in env.observation_space
        assert np.isfinite(reward) and not terminated and not truncated
        assert "success" in info
    env.close()


def test_metaworld_reset_observations_inside_declared_space_for_all_goals() -> None:
    env = envs.make_env("window-close", seed=2)
    sampler = env.get_wrapper_attr("tasks")
    goals = set()
    for seed in range(20):
        obs, _ = env.reset(seed=seed)
        assert obs in env.observation_space, seed
        goals.add(env.get_wrapper_attr("task_index"))
    assert len(sampler) == 50 and len(goals) > 1
    env.close()


def test_metaworld_seeded_reset_is_reproducible_and_seed_dependent() -> None:
    a, b = envs.make_env("window-open", seed=3), envs.make_env("window-open", seed=3)
    obs_a, _ = a.reset()
    obs_b, _ = b.reset()
    np.testing.assert_array_equal(obs_a, obs_b)
    other = envs.make_env("window-open", seed=4)
    obs_other, _ = other.reset()
    assert not np.array_equal(obs_a[36:], obs_other[36:])  # another goal
    for env in (a, b, other):
        env.close()
