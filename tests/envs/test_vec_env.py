"""make_vec_env and the seeding of make_env."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import dtail.envs as envs


def test_make_env_seed_is_the_first_reset_seed() -> None:
    a = envs.make_env("pendulum", seed=5)
    b = envs.make_env("pendulum")
    np.testing.assert_array_equal(a.reset()[0], b.reset(seed=5)[0])
    np.testing.assert_array_equal(a.reset()[0], b.reset()[0])  # the stream continues alike
    assert a.get_wrapper_attr("initial_seed") == 5


def test_sync_vec_env_seeds_env_i_with_seed_plus_i() -> None:
    vec = envs.make_vec_env("pendulum", 2, seed=10)
    assert isinstance(vec, gym.vector.SyncVectorEnv) and vec.num_envs == 2
    obs, _ = vec.reset()
    for i in range(2):
        np.testing.assert_array_equal(obs[i], envs.make_env("pendulum", seed=10 + i).reset()[0])
    for _ in range(200):
        obs, reward, _, truncated, info = vec.step(vec.action_space.sample())
    assert truncated.all() and obs.shape == (2, 3) and reward.shape == (2,)
    assert info["_is_success"].all() and info["is_success"].dtype == bool
    vec.close()


def test_sync_vec_env_metaworld() -> None:
    vec = envs.make_vec_env("window-open", 2, seed=0)
    obs, _ = vec.reset()
    assert obs.shape == (2, 39)
    obs, *_ = vec.step(vec.action_space.sample())
    assert obs in vec.observation_space
    assert vec.get_attr("physics") == ({}, {})
    vec.close()


def test_subproc_vec_env() -> None:
    vec = envs.make_vec_env("cartpole-continuous", 2, seed=0, vectorization="subproc")
    assert isinstance(vec, gym.vector.AsyncVectorEnv)
    obs, _ = vec.reset()
    expected = envs.make_env("cartpole-continuous", seed=1).reset()[0]
    np.testing.assert_array_equal(obs[1], expected)
    vec.step(vec.action_space.sample())
    vec.close()


def test_vec_env_argument_errors() -> None:
    with pytest.raises(ValueError, match="vectorization must be 'sync' or 'subproc'"):
        envs.make_vec_env("pendulum", 2, seed=0, vectorization="dummy")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="n_envs must be a positive int"):
        envs.make_vec_env("pendulum", 0, seed=0)
    with pytest.raises(ValueError, match="unknown env 'pendulm'"):
        envs.make_vec_env("pendulm", 2, seed=0)
