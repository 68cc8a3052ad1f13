"""Success of an episode (DESIGN.md §3): one rule per registry entry, two ways to apply it.

Each rule is a small streaming reducer over the steps of an episode: ``start()`` gives the
initial state, ``update(state, obs=..., terminated=..., info=...)`` folds in one step (the
observation *after* the step, whether that step terminated the episode, the step's info
dict) and ``decide(state)`` says whether the episode succeeded. The same reducer serves

- `EpisodeSuccess`, the wrapper every dtail env carries, which writes ``info["is_success"]``
  at the last step of each episode (terminated or truncated), and
- `check_trajectory`, which replays a recorded trajectory through the rule.

So live episodes and stored trajectories are judged by one implementation.
"""

from __future__ import annotations

import abc
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium.utils import RecordConstructorArgs

__all__ = [
    "CosineAboveForLastSteps",
    "EpisodeSuccess",
    "InfoFlagCount",
    "InfoFlagEver",
    "SuccessRule",
    "SurvivesSteps",
    "Terminates",
    "TrajectoryLike",
    "check_trajectory",
]


class TrajectoryLike(Protocol):
    """What `check_trajectory` reads from a trajectory (duck-typed).

    Attributes:
        obs: (T+1, d) observations, ``obs[0]`` from reset, ``obs[t+1]`` after step t.
        acts: T actions (only its length is read).
        infos: T per-step info dicts; may be empty for rules that do not read infos.
        terminal: True when the episode ended by termination (not truncation).
    """

    obs: Any
    acts: Any
    infos: Any
    terminal: bool


class SuccessRule(abc.ABC):
    """A success test of an episode, applied step by step (see the module docstring)."""

    #: Whether the rule reads the per-step info dicts.
    needs_infos: bool = False

    @property
    @abc.abstractmethod
    def description(self) -> str:
        """The rule in words, as listed by `dtail.envs.list_tasks`."""

    @abc.abstractmethod
    def start(self) -> Any:
        """The state before the first step of an episode."""

    @abc.abstractmethod
    def update(self, state: Any, *, obs: Any, terminated: bool, info: Mapping[str, Any]) -> Any:
        """The state after one more step (``obs`` is the observation after that step)."""

    @abc.abstractmethod
    def decide(self, state: Any) -> bool:
        """Whether an episode that ended in ``state`` succeeded."""


@dataclass(frozen=True)
class CosineAboveForLastSteps(SuccessRule):
    """``obs[index]`` (cos θ for Pendulum) > ``threshold`` on each of the last ``steps`` steps.

    The state is the length of the current run of qualifying steps, so an episode shorter
    than ``steps`` fails.
    """

    threshold: float = 0.9
    steps: int = 50
    index: int = 0

    @property
    def description(self) -> str:
        return (
            f"cos θ (obs[{self.index}]) > {self.threshold} on every one of the last "
            f"{self.steps} steps"
        )

    def start(self) -> int:
        return 0

    def update(self, state: int, *, obs: Any, terminated: bool, info: Mapping[str, Any]) -> int:
        return state + 1 if float(np.asarray(obs).reshape(-1)[self.index]) > self.threshold else 0

    def decide(self, state: int) -> bool:
        return state >= self.steps


@dataclass(frozen=True)
class SurvivesSteps(SuccessRule):
    """The episode lasts ``steps`` steps, i.e. it did not terminate before step ``steps``."""

    steps: int = 500

    @property
    def description(self) -> str:
        return f"not terminated before step {self.steps} (the episode reaches {self.steps} steps)"

    def start(self) -> int:
        return 0

    def update(self, state: int, *, obs: Any, terminated: bool, info: Mapping[str, Any]) -> int:
        return state + 1

    def decide(self, state: int) -> bool:
        return state >= self.steps


@dataclass(frozen=True)
class Terminates(SuccessRule):
    """The episode ends by termination (Acrobot: the tip swung above the line)."""

    @property
    def description(self) -> str:
        return "terminated (the tip reached above the line), not truncated"

    def start(self) -> bool:
        return False

    def update(self, state: bool, *, obs: Any, terminated: bool, info: Mapping[str, Any]) -> bool:
        return bool(terminated)

    def decide(self, state: bool) -> bool:
        return state


@dataclass(frozen=True)
class InfoFlagEver(SuccessRule):
    """``info[key]`` is truthy on at least one step (Meta-World: ``info["success"]`` ever 1)."""

    key: str = "success"
    needs_infos = True

    @property
    def description(self) -> str:
        return f'info["{self.key}"] is 1 on at least one step'

    def start(self) -> bool:
        return False

    def update(self, state: bool, *, obs: Any, terminated: bool, info: Mapping[str, Any]) -> bool:
        return state or bool(info.get(self.key, False))

    def decide(self, state: bool) -> bool:
        return state


@dataclass(frozen=True)
class InfoFlagCount(SuccessRule):
    """``info[key]`` is truthy on at least ``min_steps`` steps (Adroit: ≥ 25 steps)."""

    key: str = "success"
    min_steps: int = 25
    needs_infos = True

    @property
    def description(self) -> str:
        return f'info["{self.key}"] is true on at least {self.min_steps} steps'

    def start(self) -> int:
        return 0

    def update(self, state: int, *, obs: Any, terminated: bool, info: Mapping[str, Any]) -> int:
        return state + int(bool(info.get(self.key, False)))

    def decide(self, state: int) -> bool:
        return state >= self.min_steps


def check_trajectory(rule: SuccessRule, trajectory: TrajectoryLike) -> bool:
    """Replay ``trajectory`` through ``rule`` and return whether the episode succeeded.

    Raises:
        ValueError: ``obs`` is not (T+1, d) for T = len(acts), ``infos`` is neither empty nor
            of length T, or the rule reads infos and the trajectory has none.
    """
    obs = np.asarray(trajectory.obs)
    n_steps = len(trajectory.acts)
    if obs.ndim != 2 or obs.shape[0] != n_steps + 1:
        raise ValueError(
            f"trajectory.obs must have shape (T+1, d) = ({n_steps + 1}, d) for "
            f"T = len(acts) = {n_steps}, got {obs.shape}"
        )
    infos: Sequence[Mapping[str, Any]] = list(trajectory.infos or ())
    if infos and len(infos) != n_steps:
        raise ValueError(
            f"trajectory.infos must be empty or hold one dict per step ({n_steps}), "
            f"got {len(infos)}"
        )
    if rule.needs_infos and n_steps > 0 and not infos:
        raise ValueError(
            f"the success rule '{rule.description}' reads per-step infos, "
            "but trajectory.infos is empty"
        )
    terminal = bool(trajectory.terminal)
    state = rule.start()
    for t in range(n_steps):
        state = rule.update(
            state,
            obs=obs[t + 1],
            terminated=terminal and t == n_steps - 1,
            info=infos[t] if infos else {},
        )
    return rule.decide(state)


class EpisodeSuccess(gym.Wrapper[Any, Any, Any, Any], RecordConstructorArgs):
    """Writes ``info["is_success"]`` (a bool) at the last step of every episode.

    The last step is the one that returns ``terminated or truncated``; the verdict comes from
    the success rule of registry entry ``task`` (`dtail.envs.get_task`). The task name is
    readable as ``env.get_wrapper_attr("task")``.

    Args:
        env: the environment, already time-limited at the task's horizon.
        task: registered dtail task name whose success rule applies.
    """

    def __init__(self, env: gym.Env[Any, Any], *, task: str) -> None:
        from dtail.envs.registry import get_task

        RecordConstructorArgs.__init__(self, task=task)
        gym.Wrapper.__init__(self, env)
        self.task = task
        self.rule = get_task(task).success
        self._state = self.rule.start()

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        self._state = self.rule.start()
        return self.env.reset(seed=seed, options=options)

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._state = self.rule.update(self._state, obs=obs, terminated=terminated, info=info)
        if terminated or truncated:
            info["is_success"] = bool(self.rule.decide(self._state))
        return obs, reward, terminated, truncated, info
