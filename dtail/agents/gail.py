"""GAIL (Ho & Ermon, 2016) on the adversarial core: one task, a discriminator on
state–action pairs, the reward softplus(ℓ) = −log(1 − D), PPO or TRPO. Everything it does
is the core's iteration; this file states its defaults, its one training phase and the
fine-tuning to a second task (the "GAIL → fine-tuning" row of the chapter-5 tables)."""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

from dtail.agents.core import AdversarialAgent, AdversarialConfig, as_task_ref
from dtail.data import Demonstrations

__all__ = ["GAIL", "GAILConfig"]


@dataclass
class GAILConfig(AdversarialConfig):
    """GAIL's hyper-parameters: the core's (`AdversarialConfig`), with GAIL's defaults —
    D on (s, a), rollout negatives, no BC term, the final policy; smaller PPO steps on the
    moving reward than the core's and a normalized reward (measured in
    benchmarks/gail_vs_imitation.py, docs/benchmarks.md)."""

    n_epochs: int = 5
    """PPO epochs per iteration."""
    target_kl: float | None = 0.01
    """PPO: stop epochs early past 1.5 × this KL (None: never)."""
    normalize_reward: bool = True
    """Divide the learned reward by the running std of its discounted return (measured:
    no evaluation below 90 % after first reaching 95 % on 3 seeds of Pendulum and CartPole,
    against 2–25 such dips without it; docs/benchmarks.md)."""

    _label: ClassVar[str] = "GAIL"


class GAIL(AdversarialAgent):
    """Generative adversarial imitation learning.

    Args:
        task: a dtail env name, ``{"name": ..., "physics": {...}}`` or a Gymnasium env (Box
            or Discrete actions).
        demos: expert demonstrations of the task.
        config: `GAILConfig` or a mapping (e.g. ``{"learner": "trpo"}``); None: defaults.
        seed: seeds network initialization, action noise, sampling and env resets.
        tensorboard_log: folder for TensorBoard scalars (None: no logging).
        verbose: 0 silent, 1 progress bar.

    Example::

        agent = GAIL("pendulum", demos, seed=0)
        agent.train(200_000)
        action, _ = agent.predict(obs, deterministic=True)
        agent.save("gail.pt"); agent = GAIL.load("gail.pt")
    """

    config_class = GAILConfig
    name = "GAIL"
    checkpoint_format = "dtail.GAIL"
    phase_names = ("train", "finetune")
    config: GAILConfig

    def train(
        self,
        total_timesteps: int,
        *,
        checkpoint_path: str | os.PathLike[str] | None = None,
        checkpoint_every: int = 10,
        callback: Callable[[GAIL, dict[str, float]], bool | None] | None = None,
    ) -> GAIL:
        """Trains until the training phase has `total_timesteps` env steps (a resumed
        agent continues where it stopped). `callback(agent, stats)` runs after every
        iteration; returning False stops training."""
        self._check_steps(total_timesteps, checkpoint_every)
        if len(self.tasks) > 1:
            raise RuntimeError("train() is the first task's phase; this agent is fine-tuning")
        return self._loop(
            "train", total_timesteps, lambda: 0, checkpoint_path, checkpoint_every, callback
        )

    def finetune(
        self,
        task: Any,
        demos: Demonstrations,
        *,
        total_timesteps: int,
        checkpoint_path: str | os.PathLike[str] | None = None,
        checkpoint_every: int = 10,
        callback: Callable[[GAIL, dict[str, float]], bool | None] | None = None,
    ) -> GAIL:
        """Continues training on a second task with its own demonstrations and a fresh
        discriminator, the same policy network (zero-padded), no review of the first task:
        plain fine-tuning. `predict(..., task=0)` still acts in the first task."""
        self._check_steps(total_timesteps, checkpoint_every)
        ref = as_task_ref(task)
        if len(self.tasks) == 1:
            if ref == self.source.ref:
                raise ValueError("the fine-tuning task is the task GAIL was trained on")
            self._add_task(ref, demos)
        elif self.tasks[1].ref != ref:
            raise ValueError(
                f"this agent already fine-tunes on {self.tasks[1].ref.name!r}, not {ref.name!r}"
            )
        return self._loop(
            "finetune", total_timesteps, lambda: 1, checkpoint_path, checkpoint_every, callback
        )
