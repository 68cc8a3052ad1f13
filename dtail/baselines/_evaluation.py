"""A minimal evaluation loop for the baselines' own tests and benchmark.

It follows the protocol of DESIGN.md §3 (deterministic actions, one seeded reset per episode,
the env's ``info["is_success"]``); `dtail.eval.evaluate` is the project's full version.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from dtail.envs import make_env
from dtail.envs.physics import Physics

__all__ = ["LocalEval", "evaluate_episodes"]


@dataclass(frozen=True)
class LocalEval:
    """Success rate (fraction in [0, 1]) and return statistics of ``n_episodes`` episodes."""

    task: str
    n_episodes: int
    seed: int
    success_rate: float
    mean_return: float
    std_return: float
    mean_length: float


def evaluate_episodes(
    policy: Any,
    task: str,
    *,
    n_episodes: int,
    seed: int,
    physics: Physics | None = None,
    predict_kwargs: dict[str, Any] | None = None,
) -> LocalEval:
    """Run ``n_episodes`` deterministic episodes; episode i resets with ``seed + i``.

    Args:
        policy: anything with SB3's ``predict(obs, deterministic=True) -> (action, state)``
            taking native observations of ``task``.
        task: a dtail task name.
        n_episodes: number of episodes (≥ 1).
        seed: seed of the first episode.
        physics: MuJoCo overrides.
        predict_kwargs: extra keyword arguments of ``predict`` (``{"task": ...}``).
    """
    if n_episodes < 1:
        raise ValueError(f"n_episodes must be ≥ 1, got {n_episodes!r}")
    env = make_env(task, physics=physics)
    kwargs = dict(predict_kwargs or {})
    successes, returns, lengths = [], [], []
    try:
        for i in range(n_episodes):
            obs, _ = env.reset(seed=seed + i)
            total, steps, done = 0.0, 0, False
            info: dict[str, Any] = {}
            while not done:
                action, _ = policy.predict(obs, deterministic=True, **kwargs)
                obs, reward, terminated, truncated, info = env.step(action)
                total += float(reward)
                steps += 1
                done = terminated or truncated
            successes.append(bool(info["is_success"]))
            returns.append(total)
            lengths.append(steps)
    finally:
        env.close()
    return LocalEval(
        task=task,
        n_episodes=n_episodes,
        seed=seed,
        success_rate=float(np.mean(successes)),
        mean_return=float(np.mean(returns)),
        std_return=float(np.std(returns)),
        mean_length=float(np.mean(lengths)),
    )
