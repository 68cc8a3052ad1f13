"""PaddedTaskEnv and the padded-space helpers."""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.vec_env import DummyVecEnv

from dtail.baselines import (
    PaddedTaskEnv,
    make_padded_vec_env,
    native_action,
    pad_observation,
    padded_spaces,
)
from dtail.envs import make_env


class _RecordingEnv(gym.Env[np.ndarray, np.ndarray]):
    """A 2-dim observation, Box([-2, 0], [2, 10]) action env that records its actions."""

    def __init__(self) -> None:
        self.observation_space = spaces.Box(-5.0, 5.0, shape=(2,), dtype=np.float32)
        self.action_space = spaces.Box(
            np.array([-2.0, 0.0], dtype=np.float32), np.array([2.0, 10.0], dtype=np.float32)
        )
        self.actions: list[np.ndarray] = []

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        return np.array([1.5, -2.5], dtype=np.float32), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        self.actions.append(np.asarray(action).copy())
        return np.array([0.25, 4.0], dtype=np.float32), 1.0, False, False, {}


def test_observation_is_zero_padded() -> None:
    env = PaddedTaskEnv(make_env("pendulum", seed=0), obs_dim=4, act_dim=1)
    native, _ = make_env("pendulum", seed=0).reset()
    obs, _ = env.reset()
    assert env.observation_space.shape == (4,)
    assert obs.shape == (4,) and obs.dtype == np.float32
    np.testing.assert_array_equal(obs[:3], native)
    assert obs[3] == 0.0
    obs, *_ = env.step(env.action_space.sample())
    assert obs[3] == 0.0 and env.observation_space.contains(obs)


def test_one_hot_task_id() -> None:
    env = PaddedTaskEnv(_RecordingEnv(), obs_dim=4, act_dim=3, task_index=1, n_tasks=3)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.shape == (7,)
    np.testing.assert_array_equal(obs, [1.5, -2.5, 0.0, 0.0, 0.0, 1.0, 0.0])
    obs, *_ = env.step(np.zeros(3, dtype=np.float32))
    np.testing.assert_array_equal(obs, [0.25, 4.0, 0.0, 0.0, 0.0, 1.0, 0.0])


def test_action_is_sliced_clipped_and_rescaled() -> None:
    inner = _RecordingEnv()
    env = PaddedTaskEnv(inner, obs_dim=2, act_dim=3)
    assert env.action_space == spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
    env.reset(seed=0)
    for padded, expected in [
        ([-1.0, -1.0, 0.7], [-2.0, 0.0]),
        ([1.0, 1.0, -0.3], [2.0, 10.0]),
        ([0.0, 0.0, 0.0], [0.0, 5.0]),
        ([0.5, -0.5, 9.0], [1.0, 2.5]),
        ([3.0, -7.0, 0.0], [2.0, 0.0]),  # clipped to [-1, 1] first
    ]:
        env.step(np.array(padded, dtype=np.float32))
        np.testing.assert_allclose(inner.actions[-1], expected, rtol=0, atol=1e-6)
        assert inner.actions[-1].shape == (2,)
        assert inner.actions[-1].dtype == np.float32
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        env.step(np.zeros(2, dtype=np.float32))


def test_pendulum_action_rescaling() -> None:
    np.testing.assert_allclose(native_action([0.5], low=[-2.0], high=[2.0]), [1.0])
    batch = native_action(
        np.array([[1.0, 0.2], [-1.5, 0.0]]), low=np.array([-2.0]), high=np.array([2.0])
    )
    np.testing.assert_allclose(batch, [[2.0], [-2.0]])


def test_pad_observation_batch_and_errors() -> None:
    out = pad_observation(np.ones((5, 3)), obs_dim=4, task_index=0, n_tasks=2)
    assert out.shape == (5, 6) and out.dtype == np.float32
    np.testing.assert_array_equal(out[:, 3], 0.0)
    np.testing.assert_array_equal(out[:, 4:], [[1.0, 0.0]] * 5)
    with pytest.raises(ValueError, match="obs_dim"):
        pad_observation(np.ones(5), obs_dim=4)
    with pytest.raises(ValueError, match="task_index"):
        pad_observation(np.ones(3), obs_dim=4, n_tasks=2)


@pytest.mark.parametrize("n_tasks", [None, 2])
def test_check_env(n_tasks: int | None) -> None:
    env = PaddedTaskEnv(
        make_env("pendulum", seed=0),
        obs_dim=5,
        act_dim=2,
        task_index=0 if n_tasks else None,
        n_tasks=n_tasks,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # advice only: infinite bounds, wrapped env
        check_env(env, skip_render_check=True)


def test_discrete_task_is_refused() -> None:
    with pytest.raises(ValueError, match=r"'cartpole'.*Discrete.*'cartpole-continuous'"):
        PaddedTaskEnv(make_env("cartpole"), obs_dim=4, act_dim=1, task="cartpole")
    with pytest.raises(ValueError, match=r"'cartpole'.*'cartpole-continuous'"):
        padded_spaces(["pendulum", "cartpole"])
    with pytest.raises(ValueError, match=r"'acrobot'.*Discrete"):
        make_padded_vec_env("acrobot", 2, seed=0, obs_dim=6, act_dim=1)


def test_bad_sizes_are_refused() -> None:
    with pytest.raises(ValueError, match="obs_dim=2"):
        PaddedTaskEnv(make_env("pendulum"), obs_dim=2, act_dim=1, task="pendulum")
    with pytest.raises(ValueError, match="act_dim"):
        PaddedTaskEnv(_RecordingEnv(), obs_dim=2, act_dim=1)
    with pytest.raises(ValueError, match="n_tasks"):
        PaddedTaskEnv(_RecordingEnv(), obs_dim=2, act_dim=2, task_index=0)
    with pytest.raises(ValueError, match="task_index"):
        PaddedTaskEnv(_RecordingEnv(), obs_dim=2, act_dim=2, task_index=2, n_tasks=2)


def test_padded_spaces() -> None:
    assert padded_spaces(["pendulum", "cartpole-continuous"]) == (4, 1)
    assert padded_spaces(["pendulum"]) == (3, 1)
    with pytest.raises(ValueError, match="at least one"):
        padded_spaces([])
    with pytest.raises(ValueError, match="pendulum"):
        padded_spaces(["pendulm"])


def test_make_padded_vec_env() -> None:
    venv = make_padded_vec_env("pendulum", 3, seed=7, obs_dim=4, act_dim=2, task_index=0, n_tasks=2)
    assert isinstance(venv, DummyVecEnv) and venv.num_envs == 3
    assert venv.observation_space.shape == (6,)
    assert venv.action_space.shape == (2,)
    obs = venv.reset()
    assert obs.shape == (3, 6)
    np.testing.assert_array_equal(obs[:, 3], 0.0)
    np.testing.assert_array_equal(obs[:, 4:], [[1.0, 0.0]] * 3)
    for i in range(3):  # sub-env i is make_env(name, seed=seed + i)
        native, _ = make_env("pendulum", seed=7 + i).reset()
        np.testing.assert_array_equal(obs[i, :3], native)
    obs, rew, _, _ = venv.step(np.zeros((3, 2), dtype=np.float32))
    assert obs.shape == (3, 6) and rew.shape == (3,)
    venv.close()
    with pytest.raises(ValueError, match="n_envs"):
        make_padded_vec_env("pendulum", 0, seed=0, obs_dim=4, act_dim=1)
    with pytest.raises(ValueError, match="vectorization"):
        make_padded_vec_env("pendulum", 1, seed=0, obs_dim=4, act_dim=1, vectorization="x")  # type: ignore[arg-type]


def test_vec_env_reports_success_and_native_returns() -> None:
    venv = make_padded_vec_env("cartpole-continuous", 1, seed=0, obs_dim=4, act_dim=1)
    venv.reset()
    for _ in range(600):
        _, _, done, infos = venv.step(np.ones((1, 1), dtype=np.float32))
        if done[0]:
            break
    assert done[0]
    assert infos[0]["is_success"] is False  # always pushing right falls over
    assert infos[0]["episode"]["l"] < 500
    venv.close()
