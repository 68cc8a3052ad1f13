"""Tasks as the adversarial agents see them: a registered dtail env (with physics
overrides) or a user's Gymnasium env, its demonstrations, and its slot in the shared
zero-padded layout."""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from dtail.data import Demonstrations, ReplayBuffer, RunningMeanStd

__all__ = ["TaskRef", "TaskSlot", "as_task_ref"]


@dataclass(frozen=True)
class TaskRef:
    """A task: a dtail env name with optional physics overrides, or a Gymnasium env."""

    name: str
    physics: Mapping[str, Any] | None = None
    env: gym.Env[Any, Any] | None = field(default=None, compare=False, repr=False)

    def make(self, *, seed: int | None = None) -> gym.Env[Any, Any]:
        """A fresh env of this task."""
        if self.env is None:
            from dtail.envs import make_env

            return make_env(
                self.name, seed=seed, physics=dict(self.physics) if self.physics else None
            )
        if self.env.spec is not None:
            try:
                return self.env.spec.make()
            except Exception:
                pass
        return copy.deepcopy(self.env)

    @property
    def horizon(self) -> int:
        """Episode length (the registry's horizon, or the env's TimeLimit)."""
        if self.env is None:
            from dtail.envs import get_task

            return get_task(self.name).horizon
        steps = self.env.spec.max_episode_steps if self.env.spec is not None else None
        if not steps:
            raise ValueError(
                f"the env {self.name!r} has no max_episode_steps; wrap it in a TimeLimit"
            )
        return int(steps)

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "physics": dict(self.physics) if self.physics else None}


def as_task_ref(task: Any) -> TaskRef:
    """Accepts a dtail env name, `{"name": ..., "physics": ...}`, a TaskRef or a gym.Env."""
    if isinstance(task, TaskRef):
        return task
    if isinstance(task, str):
        from dtail.envs import get_task

        get_task(task)  # raises with close matches when unknown
        return TaskRef(task)
    if isinstance(task, Mapping):
        unknown = set(task) - {"name", "physics"}
        if unknown or "name" not in task:
            raise ValueError(
                f"a task mapping needs 'name' (and optional 'physics'), got {dict(task)}"
            )
        ref = as_task_ref(str(task["name"]))
        physics = task.get("physics") or None
        return TaskRef(ref.name, dict(physics) if physics else None)
    if isinstance(task, gym.Env):
        name = task.spec.id if task.spec is not None else type(task.unwrapped).__name__
        return TaskRef(name, None, task)
    raise TypeError(
        "a task must be a dtail env name, a mapping with 'name', or a gymnasium.Env; "
        f"got {type(task).__name__}"
    )


@dataclass
class TaskSlot:
    """Everything the agent keeps per task.

    Actions are handled in normalized coordinates: the policy's output in [-1, 1] is
    rescaled to the env's [low, high]; demonstration actions are mapped the other way.
    """

    index: int
    ref: TaskRef
    demos: Demonstrations
    obs_dim: int
    act_dim: int
    act_low: np.ndarray
    act_high: np.ndarray
    horizon: int
    obs_rms: RunningMeanStd | None = None
    buffer: ReplayBuffer | None = None

    @classmethod
    def create(cls, index: int, task: Any, demos: Demonstrations) -> TaskSlot:
        ref = as_task_ref(task)
        if not isinstance(demos, Demonstrations):
            raise TypeError(
                f"demonstrations must be a dtail.data.Demonstrations, got {type(demos).__name__}"
            )
        env = ref.make()
        try:
            obs_space, act_space = env.observation_space, env.action_space
        finally:
            env.close()
        if not isinstance(obs_space, gym.spaces.Box) or len(obs_space.shape) != 1:
            raise ValueError(f"task {ref.name!r}: observations must be a 1-D Box, got {obs_space}")
        if not isinstance(act_space, gym.spaces.Box) or len(act_space.shape) != 1:
            raise ValueError(
                f"task {ref.name!r}: DTAIL-GAN needs a 1-D Box action space, got {act_space}"
                + (" (use 'cartpole-continuous' for CartPole)" if "cartpole" in ref.name else "")
            )
        if not np.all(np.isfinite(act_space.low)) or not np.all(np.isfinite(act_space.high)):
            raise ValueError(
                f"task {ref.name!r}: the action space must be bounded, got {act_space}"
            )
        obs_dim, act_dim = int(obs_space.shape[0]), int(act_space.shape[0])
        if len(demos) == 0:
            raise ValueError(f"task {ref.name!r}: the demonstrations are empty")
        if demos.discrete or demos.obs_dim != obs_dim or demos.act_dim != act_dim:
            kind = "discrete" if demos.discrete else f"(T, {demos.act_dim})"
            raise ValueError(
                f"task {ref.name!r}: demonstrations have obs (T+1, {demos.obs_dim}) and acts "
                f"{kind}, but the env has obs (T+1, {obs_dim}) and acts (T, {act_dim})"
            )
        if ref.env is None and demos.task != ref.name:
            raise ValueError(
                f"demonstrations are of task {demos.task!r} but {ref.name!r} was expected"
            )
        for i, traj in enumerate(demos):
            if not (np.all(np.isfinite(traj.obs)) and np.all(np.isfinite(traj.acts))):
                raise ValueError(f"task {ref.name!r}: demonstration {i} contains NaN or inf")
        return cls(
            index=index,
            ref=ref,
            demos=demos,
            obs_dim=obs_dim,
            act_dim=act_dim,
            act_low=act_space.low.astype(np.float32),
            act_high=act_space.high.astype(np.float32),
            horizon=ref.horizon,
        )

    def normalize_actions(self, act: np.ndarray) -> np.ndarray:
        """Env actions → [-1, 1]."""
        mid = (self.act_high + self.act_low) / 2
        half = (self.act_high - self.act_low) / 2
        return np.clip((act - mid) / half, -1.0, 1.0).astype(np.float32)

    def env_actions(self, act: np.ndarray) -> np.ndarray:
        """Normalized (padded) actions → env actions (first act_dim dims, clipped, rescaled)."""
        a = np.clip(act[..., : self.act_dim], -1.0, 1.0)
        mid = (self.act_high + self.act_low) / 2
        half = (self.act_high - self.act_low) / 2
        return (mid + a * half).astype(np.float32)
