"""The true-reward upper bounds: PPO (stable-baselines3) or TRPO (sb3-contrib) on a task's
own reward, with the tuned per-task settings of the experts (`dtail.experts`)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from stable_baselines3.common.base_class import BaseAlgorithm

__all__ = ["RL_ALGOS", "train_rl"]

RL_ALGOS = ("ppo", "trpo")


def train_rl(
    task: str,
    *,
    algo: str = "ppo",
    total_timesteps: int | None = None,
    seed: int,
    physics: Mapping[str, Any] | None = None,
    hyperparams: Mapping[str, Any] | None = None,
    progress_bar: bool = False,
) -> BaseAlgorithm:
    """Trains PPO or TRPO on `task`'s true reward (None budget: the tuned one) — the
    "PPO" / "TRPO" rows of the tables. Evaluate with `dtail.eval.evaluate(model, task, ...)`."""
    if algo not in RL_ALGOS:
        raise ValueError(f"algo must be one of {RL_ALGOS}, got {algo!r}")
    from dtail.experts import train_expert

    return train_expert(
        task,
        algo=algo,
        total_timesteps=total_timesteps,
        seed=seed,
        physics=physics,
        hyperparams=hyperparams,
        progress_bar=progress_bar,
    )
