"""An adversarial agent that learns its tasks one after another (continual adaptation,
DESIGN.md §4.1, docs/continual.md): task 0 by `train`, then one task per `adapt` call, each
in a phase of its own ("adapt", "adapt2", …; `dtail.adaptation.continual.adapt_phase`).

At every iteration of task k's phase a repetition schedule or a review selector
(`dtail.adaptation`) decides whether to learn task k or to review one of the earlier tasks
0..k−1, and which. This module keeps the bookkeeping any such agent needs, so that an
agent file states only its own choices:

- adding a task, continuing a phase (a resumed agent), refusing a task learned earlier;
- the selector's state: restored into the selector given on resume, handed to the next
  phase's selector (`inherit`), checkpointed (`schedule_state`, `schedule_history`);
- reviews counted per phase (`reviews_per_phase`) and the retention probe (`demo_errors`);
- the *anchor*: the actor frozen when a new task's phase begins, with the states of every
  earlier task to hold it on (what a distillation term compares with; the agent decides
  whether to take one, in `_begin_adaptation`).
"""

from __future__ import annotations

import copy
import os
from collections.abc import Callable, Mapping
from typing import Any, TypeVar

import numpy as np
import torch
from torch import nn

from dtail.adaptation.continual import ReviewSelector, UniformReview, adapt_phase, probe_errors
from dtail.adaptation.schedules import Schedule
from dtail.agents.core.base import AdversarialAgent, AdversarialConfig, Phase
from dtail.agents.core.policy import state_copy
from dtail.agents.core.tasks import TaskSlot, as_task_ref
from dtail.data import Demonstrations

__all__ = ["ContinualAgent"]

CA = TypeVar("CA", bound="ContinualAgent")


class ContinualAgent(AdversarialAgent):
    """Base class of an adversarial agent trained on a source task, then adapted to one
    new task after another while it reviews the earlier ones (see the module docstring).

    Args:
        source_task: a dtail env name, ``{"name": ..., "physics": {...}}`` or a Gymnasium env.
        source_demos: expert demonstrations of the source task.
        config: the agent's config class or a mapping; None: the defaults.
        seed: seeds network initialization, action noise, sampling and env resets.
        tensorboard_log: folder for TensorBoard scalars (None: no logging).
        verbose: 0 silent, 1 progress bar.
    """

    def __init__(
        self,
        source_task: Any,
        source_demos: Demonstrations,
        *,
        config: AdversarialConfig | Mapping[str, Any] | None = None,
        seed: int,
        tensorboard_log: str | os.PathLike[str] | None = None,
        verbose: int = 1,
    ) -> None:
        super().__init__(
            source_task,
            source_demos,
            config=config,
            seed=seed,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
        )
        self.schedule_state: dict[str, Any] | None = None
        # the final schedule state of each finished adaptation phase
        self.schedule_history: dict[str, dict[str, Any]] = {}
        # the states of the earlier tasks and the actor frozen when adaptation began
        self.anchor: dict[str, Any] | None = None
        # built from `anchor` on first use: per earlier task, its frozen actor
        self._frozen: list[nn.Sequential] | None = None

    # -- the tasks ------------------------------------------------------------------------

    @property
    def target(self) -> TaskSlot | None:
        """The first target task's slot (after `adapt`)."""
        return self.tasks[1] if len(self.tasks) > 1 else None

    @property
    def latest(self) -> TaskSlot:
        """The task added last (the one the current adaptation learns)."""
        return self.tasks[len(self.tasks) - 1]

    @staticmethod
    def _adapting(phase: str) -> bool:
        """Whether `phase` is an adaptation phase ("adapt", "adapt2", …)."""
        return phase.startswith("adapt")

    def _new_task_step(self, c: int, phase: str) -> bool:
        """Whether this iteration learns the task being added (not a review, not the source)."""
        return self._adapting(phase) and c == self.latest.index

    def reviews_per_phase(self) -> dict[str, list[int]]:
        """Per adaptation phase, the iterations spent reviewing each earlier task (the
        phase's last task is the one it learned and is left out)."""
        out = {}
        for k in range(1, len(self.tasks)):
            p = self.counters.phases.get(adapt_phase(k))
            if p is not None:
                out[adapt_phase(k)] = list(p.task_iterations[:k])
        return out

    def demo_errors(self, n: int | None = None) -> np.ndarray:
        """`dtail.adaptation.continual.probe_errors` of the first `n` tasks (default: all)."""
        return probe_errors(self, len(self.tasks) if n is None else n)

    # -- training loops -------------------------------------------------------------------

    def train(
        self: CA,
        total_timesteps: int,
        *,
        checkpoint_path: str | os.PathLike[str] | None = None,
        checkpoint_every: int = 10,
        callback: Callable[[CA, dict[str, float]], bool | None] | None = None,
    ) -> CA:
        """Trains on the source task until its phase has `total_timesteps` env steps (a
        resumed agent continues where it stopped).

        Args:
            total_timesteps: env steps of the source phase in total.
            checkpoint_path: save a checkpoint there every `checkpoint_every` iterations and at
                the end (atomically).
            callback: called after every iteration with the agent and its stats; returning
                False stops training.
        """
        self._check_steps(total_timesteps, checkpoint_every)
        if self.target is not None:
            raise RuntimeError(
                "train() is the source phase; this agent is already adapting (use adapt())"
            )
        return self._loop(
            "source", total_timesteps, lambda: 0, checkpoint_path, checkpoint_every, callback
        )

    def adapt(
        self: CA,
        target_task: Any,
        target_demos: Demonstrations,
        *,
        schedule: Schedule | ReviewSelector,
        total_timesteps: int,
        checkpoint_path: str | os.PathLike[str] | None = None,
        checkpoint_every: int = 10,
        callback: Callable[[CA, dict[str, float]], bool | None] | None = None,
    ) -> CA:
        """Adapts to `target_task` from the agent trained so far: at every iteration the
        `schedule` decides whether to review an earlier task or learn the target task, until
        the adaptation phase has `total_timesteps` env steps (reviews included).

        Called again with a new task (tasks 2, 3, …), it adds that task and learns it in a
        phase of its own (`adapt_phase(k)`: "adapt", "adapt2", …), reviewing the earlier
        tasks 0..k−1. `schedule` is either a two-task `Schedule` (``step() → bool``: review
        or not; with several earlier tasks the reviewed one is drawn uniformly, seeded from
        the agent's seed and k) or a `dtail.adaptation.continual.ReviewSelector`, which
        names the earlier task to review (e.g. `LowestRetention`, by the estimated
        retention of each earlier task; no reward, no env step).

        Calling it with the task added last continues that phase (e.g. a resumed agent
        loaded from an adaptation checkpoint); the schedule given must then be of the kind
        it was checkpointed with, and its saved state is restored into it. A task learned
        in an earlier phase, or the source, raises `ValueError`.
        """
        self._check_steps(total_timesteps, checkpoint_every)
        if not isinstance(schedule, Schedule | ReviewSelector):
            raise TypeError(
                "schedule must be a dtail schedule or review selector, "
                f"got {type(schedule).__name__}"
            )
        ref = as_task_ref(target_task)
        known = [s.index for s in self.tasks if s.ref == ref]
        if known and known[0] == 0:
            raise ValueError("the target task is the source task")
        if known and known[0] != len(self.tasks) - 1:
            raise ValueError(
                f"task {ref.name!r} was learned in an earlier phase; this agent now adapts to "
                f"{self.latest.ref.name!r} (adapt() continues the task added last or adds a "
                "new one)"
            )
        if not known:
            k = len(self.tasks)
            if k > 1:
                prev = self.counters.phases.get(adapt_phase(k - 1))
                if prev is None or prev.env_steps == 0:
                    raise ValueError(
                        f"task {self.latest.ref.name!r} has not been learned yet (its phase has "
                        f"no env steps); finish adapt() on it before adding {ref.name!r}"
                    )
            self._add_task(ref, target_demos)
            self._begin_adaptation(k)
        k = len(self.tasks) - 1
        self.counters.phases.setdefault(adapt_phase(k), Phase(task_iterations=[0] * (k + 1)))
        selector: Schedule | ReviewSelector = schedule
        if k > 1 and isinstance(schedule, Schedule):
            selector = UniformReview(schedule, seed=(self.seed * 7919 + k) % 2**32)
        if self.schedule_state is not None:
            selector.load_state_dict(self.schedule_state)
        elif k > 1:  # a new phase: a selector may start from what the last one learned
            inherit = getattr(selector, "inherit", None)
            previous = self.schedule_history.get(adapt_phase(k - 1))
            if callable(inherit) and previous is not None:
                inherit(previous)

        def pick() -> int:
            if isinstance(selector, Schedule):  # the two-task protocol
                review = selector.step()
                self.schedule_state = selector.state_dict()
                return 0 if review else 1
            j = selector.choose(k, lambda: self.demo_errors(k))
            self.schedule_state = selector.state_dict()
            return k if j is None else j

        return self._loop(
            adapt_phase(k), total_timesteps, pick, checkpoint_path, checkpoint_every, callback
        )

    def _begin_adaptation(self, k: int) -> None:
        """Called once when `adapt` has added task k, before its phase's first iteration
        (not when a resumed agent continues the phase): what the agent keeps of tasks
        0..k−1 (e.g. `_make_anchor`). Nothing here."""

    def _add_task(self, task: Any, demos: Demonstrations) -> TaskSlot:
        """The core's `_add_task`; the schedule state belongs to the previous phase, so a
        new task's phase starts its schedule afresh."""
        latest = len(self.tasks) - 1
        if latest >= 1 and self.schedule_state is not None:  # kept for the next selector
            self.schedule_history[adapt_phase(latest)] = self.schedule_state
        slot = super()._add_task(task, demos)
        self.schedule_state = None
        return slot

    # -- the anchor of the earlier tasks ----------------------------------------------------

    def _make_anchor(self) -> None:
        """Freezes the actor — E and each earlier task's head — and collects each earlier
        task's states (its demonstrations' and the agent's own last rollouts') for every task
        but the one just added."""
        pools = []
        for j in range(len(self.tasks) - 1):
            demo, own = self.tasks[j].buffer, self._replays.get(j)
            assert demo is not None
            states = (
                np.array(own.obs, dtype=np.float32)
                if own is not None
                else np.zeros((0, self.max_obs), np.float32)
            )
            padded = np.zeros((len(states), self.max_obs), np.float32)
            padded[:, : states.shape[1]] = states  # inputs grow at the end when padding
            pools.append(np.concatenate([np.array(demo.obs, dtype=np.float32), padded]))
        # the two-task layout ("obs" / "generator": the source), which older checkpoints
        # hold; later earlier tasks in "more"
        self.anchor = {
            "obs": pools[0],
            "embedding": state_copy(self.policy.embedding),
            "generator": state_copy(self.policy.head(0)),
        }
        if len(pools) > 1:
            self.anchor["more"] = [
                {"task": j, "obs": pools[j], "generator": state_copy(self.policy.head(j))}
                for j in range(1, len(pools))
            ]
        self._frozen = None

    def _anchor_entries(self) -> list[tuple[int, np.ndarray, dict[str, torch.Tensor]]]:
        """(task, states, frozen head) per earlier task of the anchor."""
        assert self.anchor is not None
        return [
            (0, self.anchor["obs"], self.anchor["generator"]),
            *((int(m["task"]), m["obs"], m["generator"]) for m in self.anchor.get("more", [])),
        ]

    def _frozen_actors(self) -> list[nn.Sequential]:
        """Per entry of `_anchor_entries`, the actor frozen in the anchor: its E and that
        task's head, gradient-free (built on first use)."""
        assert self.anchor is not None
        if self._frozen is None:
            self._frozen = []
            for j, _, generator in self._anchor_entries():
                e0, g0 = copy.deepcopy(self.policy.embedding), copy.deepcopy(self.policy.head(j))
                e0.load_state_dict(self.anchor["embedding"])
                g0.load_state_dict(generator)
                self._frozen.append(nn.Sequential(e0, g0).requires_grad_(False))
        return self._frozen

    # -- checkpoints ----------------------------------------------------------------------

    def _extra_state(self) -> dict[str, Any]:
        return {
            "schedule_state": self.schedule_state,
            "schedule_history": self.schedule_history,
            "anchor": self.anchor,
        }

    def _load_extra_state(self, state: Mapping[str, Any]) -> None:
        self.schedule_state = state["schedule_state"]
        self.schedule_history = dict(state.get("schedule_history") or {})
        self.anchor = state.get("anchor")
