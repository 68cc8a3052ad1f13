"""Hand-written experts for fast agent tests (no RL training inside unit tests)."""

from __future__ import annotations

import numpy as np

from dtail.data import Demonstrations, Domain, Trajectory
from dtail.envs import make_env


def pendulum_controller(obs: np.ndarray) -> np.ndarray:
    """Energy-pumping swing-up, then a PD controller near the top."""
    cos, sin, vel = obs
    theta = np.arctan2(sin, cos)
    if cos > 0.85:
        return np.array([np.clip(-(12.0 * theta + 2.5 * vel), -2, 2)], np.float32)
    energy = 0.5 * vel**2 + 15.0 * (cos - 1.0)
    return np.array([2.0 * np.sign(vel) if energy < 0 else 0.0], np.float32)


def cartpole_controller(obs: np.ndarray) -> np.ndarray:
    """A linear state-feedback controller (continuous force in [-1, 1])."""
    x, x_dot, theta, theta_dot = obs
    u = 10.0 * theta + 2.0 * theta_dot + 0.3 * x + 0.6 * x_dot
    return np.array([np.clip(u, -1.0, 1.0)], np.float32)


def cartpole_discrete_controller(obs: np.ndarray) -> np.int64:
    """The same feedback law as a bang-bang push (CartPole-v1's Discrete(2))."""
    return np.int64(cartpole_controller(obs)[0] > 0)


CONTROLLERS = {
    "pendulum": pendulum_controller,
    "cartpole-continuous": cartpole_controller,
    "cartpole": cartpole_discrete_controller,
}


def collect(task: str, n: int, seed: int) -> Demonstrations:
    """`n` demonstrations of `task` by its controller."""
    env = make_env(task)
    ctrl = CONTROLLERS[task]
    trajs = []
    for i in range(n):
        obs, _ = env.reset(seed=seed + i)
        os, acts, rews, infos = [obs], [], [], []
        while True:
            a = ctrl(obs)
            obs, r, term, trunc, info = env.step(a)
            os.append(obs)
            acts.append(a)
            rews.append(r)
            infos.append({"is_success": info.get("is_success", False)} if (term or trunc) else {})
            if term or trunc:
                break
        trajs.append(
            Trajectory(
                obs=np.array(os),
                acts=np.array(acts, np.int64 if task == "cartpole" else np.float32),
                rews=np.array(rews, np.float32),
                infos=tuple(infos),
                terminal=bool(term),
                task=task,
                domain=Domain(task),
                success=bool(info["is_success"]),
            )
        )
    env.close()
    return Demonstrations(trajs, expert="controller", seed=seed)
