"""Success rules (DESIGN.md §3) on hand-built trajectories, and info["is_success"] live."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import dtail.envs as envs


@dataclass
class Traj:
    obs: np.ndarray
    acts: np.ndarray
    infos: list[dict[str, Any]] = field(default_factory=list)
    terminal: bool = False


def _traj(n_steps: int, dim: int = 3, **kwargs: Any) -> Traj:
    return Traj(obs=np.zeros((n_steps + 1, dim)), acts=np.zeros((n_steps, 1)), **kwargs)


def _pendulum(cos_after_each_step: np.ndarray) -> Traj:
    n = len(cos_after_each_step)
    obs = np.zeros((n + 1, 3))
    obs[0, 0] = -1.0  # the reset observation is not one of "the last steps"
    obs[1:, 0] = cos_after_each_step
    return Traj(obs=obs, acts=np.zeros((n, 1)))


def test_pendulum_rule() -> None:
    up = np.full(200, 0.95)
    up[:150] = -1.0
    assert envs.is_success("pendulum", _pendulum(up))
    dip = up.copy()
    dip[170] = 0.85
    assert not envs.is_success("pendulum", _pendulum(dip))
    boundary = up.copy()
    boundary[150] = 0.9  # not > 0.9
    assert not envs.is_success("pendulum", _pendulum(boundary))
    early = np.full(200, 0.95)
    early[149] = 0.0  # outside the last 50: irrelevant
    assert envs.is_success("pendulum", _pendulum(early))
    assert envs.is_success("pendulum", _pendulum(np.full(50, 0.95)))
    assert not envs.is_success("pendulum", _pendulum(np.full(49, 0.95)))


@pytest.mark.parametrize("name", ["cartpole", "cartpole-continuous"])
def test_cartpole_rule(name: str) -> None:
    assert envs.is_success(name, _traj(500, dim=4))
    assert envs.is_success(name, _traj(500, dim=4, terminal=True))  # fell at step 500 itself
    assert not envs.is_success(name, _traj(137, dim=4, terminal=True))
    assert not envs.is_success(name, _traj(300, dim=4))  # cut short by a caller


def test_acrobot_rule() -> None:
    assert envs.is_success("acrobot", _traj(90, dim=6, terminal=True))
    assert not envs.is_success("acrobot", _traj(500, dim=6, terminal=False))


@pytest.mark.parametrize("name", ["window-open", "window-close", "drawer-open"])
def test_metaworld_rule(name: str) -> None:
    never = [{"success": 0.0} for _ in range(500)]
    assert not envs.is_success(name, _traj(500, dim=39, infos=never))
    once = [dict(info) for info in never]
    once[321]["success"] = 1.0
    assert envs.is_success(name, _traj(500, dim=39, infos=once))


@pytest.mark.parametrize("name", ["door", "hammer", "door-friction4", "hammer-mass1"])
def test_adroit_rule(name: str) -> None:
    flags = [False] * 200
    for t in range(100, 124):
        flags[t] = True
    infos = [{"success": np.bool_(flag)} for flag in flags]
    assert not envs.is_success(name, _traj(200, dim=39, infos=infos))  # 24 steps
    infos[5] = {"success": np.True_}
    assert envs.is_success(name, _traj(200, dim=39, infos=infos))  # 25 steps, not contiguous


def test_trajectory_shape_errors() -> None:
    bad = Traj(obs=np.zeros((10, 3)), acts=np.zeros((10, 1)))
    with pytest.raises(ValueError, match=r"obs must have shape \(T\+1, d\)"):
        envs.is_success("pendulum", bad)
    with pytest.raises(ValueError, match="infos must be empty or hold one dict per step"):
        envs.is_success("door", _traj(5, infos=[{}] * 4))
    with pytest.raises(ValueError, match=r"trajectory\.infos is empty"):
        envs.is_success("window-open", _traj(5))
    with pytest.raises(ValueError, match="unknown env"):
        envs.is_success("pendulumm", _traj(5))


# --------------------------------------------------------------- live: info["is_success"]


def _pendulum_expert(obs: np.ndarray) -> np.ndarray:
    cos, sin, speed = (float(x) for x in obs)
    if cos > 0.9:
        torque = -10.0 * np.arctan2(sin, cos) - 2.0 * speed
    else:  # pump energy towards the upright energy 15 (= 0.5 w² + 15 cos θ at the top)
        pump = 1.0 if 0.5 * speed**2 + 15.0 * cos < 15.0 else -1.0
        torque = 2.0 * pump * (1.0 if speed >= 0 else -1.0)
    return np.array([np.clip(torque, -2.0, 2.0)], dtype=np.float32)


def _random(env: gym.Env[Any, Any]) -> Any:
    return lambda obs: env.action_space.sample()


EXPERTS: dict[str, Any] = {
    "pendulum": _pendulum_expert,
    "cartpole": lambda o: int(o[2] + 0.5 * o[3] + 0.01 * o[0] + 0.1 * o[1] > 0),
    "cartpole-continuous": lambda o: np.array(
        [1.0 if o[2] + 0.5 * o[3] + 0.01 * o[0] + 0.1 * o[1] > 0 else -1.0], dtype=np.float32
    ),
    "acrobot": lambda o: 2 if o[5] > 0 else 0,
}


def _rollout(env: gym.Env[Any, Any], policy: Any) -> tuple[Traj, list[dict[str, Any]]]:
    obs, _ = env.reset()
    observations, actions, infos = [obs], [], []
    while True:
        action = policy(obs)
        obs, _, terminated, truncated, info = env.step(action)
        observations.append(obs)
        actions.append(action)
        infos.append(info)
        if terminated or truncated:
            traj = Traj(np.array(observations), np.array(actions), infos, bool(terminated))
            return traj, infos


@pytest.mark.parametrize("name", list(EXPERTS))
@pytest.mark.parametrize("expert", [True, False])
def test_is_success_reported_at_episode_end_and_agrees_with_rule(name: str, expert: bool) -> None:
    env = envs.make_env(name, seed=7)
    traj, infos = _rollout(env, EXPERTS[name] if expert else _random(env))
    assert "is_success" in infos[-1] and isinstance(infos[-1]["is_success"], bool)
    assert all("is_success" not in info for info in infos[:-1])
    assert infos[-1]["is_success"] == envs.is_success(name, traj)
    assert infos[-1]["is_success"] is expert  # scripted experts succeed, random play fails
    env.close()


@pytest.mark.parametrize("name", ["window-open", "door"])
def test_is_success_reported_by_mujoco_envs(name: str) -> None:
    env = envs.make_env(name, seed=0)
    traj, infos = _rollout(env, _random(env))
    assert len(infos) == envs.get_task(name).horizon
    assert infos[-1]["is_success"] == envs.is_success(name, traj)
    env.close()


def test_accepts_dtail_trajectory() -> None:
    from dtail.data import Trajectory

    env = envs.make_env("cartpole", seed=3)
    traj, infos = _rollout(env, EXPERTS["cartpole"])
    stored = Trajectory(
        obs=traj.obs,
        acts=traj.acts.astype(np.int64),
        infos=tuple(infos),
        terminal=traj.terminal,
        task="cartpole",
    )
    assert envs.is_success("cartpole", stored) is infos[-1]["is_success"] is True
