"""Reinforcement-learning kernels shared by every agent: advantages and returns."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from dtail import _rust
from dtail._arrays import as_f32

__all__ = ["gae"]


def gae(
    rewards: Any,
    values: Any,
    episode_starts: Any,
    last_values: Any,
    last_dones: Any,
    *,
    gamma: float,
    gae_lambda: float,
) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """Generalized advantage estimation over a `(T, n_envs)` rollout.

    Args:
        rewards: (T, n_envs) rewards.
        values: (T, n_envs) value estimates of the visited states.
        episode_starts: (T, n_envs), 1 where step t began a new episode.
        last_values: (n_envs,) value of the state after the last step.
        last_dones: (n_envs,), 1 where the last step ended its episode.
        gamma: discount in [0, 1].
        gae_lambda: GAE λ in [0, 1].

    Returns:
        (advantages, returns), each (T, n_envs) float32, equal to stable-baselines3's
        `RolloutBuffer.compute_returns_and_advantage`.
    """
    for name, v in (("gamma", gamma), ("gae_lambda", gae_lambda)):
        if not isinstance(v, int | float | np.floating) or not 0.0 <= float(v) <= 1.0:
            raise ValueError(f"{name} must lie in [0, 1], got {v!r}")
    r = as_f32(rewards, "rewards")
    if r.ndim != 2:
        raise ValueError(f"rewards must have shape (T, n_envs), got {r.shape}")
    return _rust.gae(
        r,
        as_f32(values, "values"),
        as_f32(episode_starts, "episode_starts"),
        as_f32(last_values, "last_values").reshape(-1),
        as_f32(last_dones, "last_dones").reshape(-1),
        float(gamma),
        float(gae_lambda),
    )
