"""Tasks as the adversarial agents see them: a registered dtail env (with physics
overrides) or a user's Gymnasium env, its demonstrations, and its slot in the shared
zero-padded layout; the `TaskSet` that owns the padding, the action masks, the
observation normalizers and the per-task demonstration buffers."""

from __future__ import annotations

import copy
import functools
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from dtail.data import Demonstrations, ReplayBuffer, RunningMeanStd
from dtail.features import FeatureLayout, TaskSpec, build_inputs

__all__ = ["ENV_ONLY", "TaskRef", "TaskSet", "TaskSlot", "as_task_ref"]


class _EnvOnly:
    """The demonstrations of a task an agent only acts in (DAIL-GAN's learner domain)."""

    def __repr__(self) -> str:
        return "ENV_ONLY"


ENV_ONLY = _EnvOnly()
"""Pass as a task's demonstrations for a task without any: its slot has no demonstration
buffer and its states are normalized by the finite bounds of its observation space
(mean (low + high) / 2, std (high − low) / 2; unbounded dimensions are left as they are)."""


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

    Actions are handled in normalized coordinates: a Box policy's output in [-1, 1] is
    rescaled to the env's [low, high] and demonstration actions are mapped the other way;
    a Discrete task's actions are one-hot vectors of length n (its `act_dim`).
    """

    index: int
    ref: TaskRef
    demos: Demonstrations | None
    """None for a task created with `ENV_ONLY` (no demonstrations)."""
    obs_dim: int
    act_dim: int
    act_low: np.ndarray
    act_high: np.ndarray
    horizon: int
    discrete: bool = False
    obs_rms: RunningMeanStd | None = None
    buffer: ReplayBuffer | None = None
    obs_bounds: tuple[np.ndarray, np.ndarray] | None = None
    """The observation space's (low, high) (what an `ENV_ONLY` task is normalized by)."""

    @classmethod
    def create(
        cls,
        index: int,
        task: Any,
        demos: Demonstrations | _EnvOnly,
        *,
        allow_discrete: bool = False,
    ) -> TaskSlot:
        """Checks the task's spaces and the demonstrations against each other (named
        `ValueError` / `TypeError` before any work); `ENV_ONLY`: a task without any."""
        ref = as_task_ref(task)
        if not isinstance(demos, Demonstrations | _EnvOnly):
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
        discrete = isinstance(act_space, gym.spaces.Discrete)
        if discrete and not allow_discrete:
            raise ValueError(
                f"task {ref.name!r}: this agent needs a 1-D Box action space, got {act_space}"
                + (" (use 'cartpole-continuous' for CartPole)" if "cartpole" in ref.name else "")
            )
        if not discrete:
            if not isinstance(act_space, gym.spaces.Box) or len(act_space.shape) != 1:
                raise ValueError(
                    f"task {ref.name!r}: actions must be a 1-D Box or a Discrete space, "
                    f"got {act_space}"
                )
            if not np.all(np.isfinite(act_space.low)) or not np.all(np.isfinite(act_space.high)):
                raise ValueError(
                    f"task {ref.name!r}: the action space must be bounded, got {act_space}"
                )
        obs_dim = int(obs_space.shape[0])
        act_dim = int(act_space.n) if discrete else int(act_space.shape[0])
        low = np.full(act_dim, -1.0, np.float32) if discrete else act_space.low
        high = np.full(act_dim, 1.0, np.float32) if discrete else act_space.high
        bounds = (obs_space.low.astype(np.float64), obs_space.high.astype(np.float64))
        if isinstance(demos, _EnvOnly):
            demos = None
        else:
            cls._check_demos(ref, demos, obs_dim=obs_dim, act_dim=act_dim, discrete=discrete)
        return cls(
            index=index,
            ref=ref,
            demos=demos,
            obs_dim=obs_dim,
            act_dim=act_dim,
            act_low=low.astype(np.float32),
            act_high=high.astype(np.float32),
            horizon=ref.horizon,
            discrete=discrete,
            obs_bounds=bounds,
        )

    @staticmethod
    def _check_demos(
        ref: TaskRef, demos: Demonstrations, *, obs_dim: int, act_dim: int, discrete: bool
    ) -> None:
        """Named `ValueError`s for demonstrations that do not fit the task's env."""
        if len(demos) == 0:
            raise ValueError(f"task {ref.name!r}: the demonstrations are empty")
        demo_act = 1 if discrete else act_dim
        if demos.discrete != discrete or demos.obs_dim != obs_dim or demos.act_dim != demo_act:
            kind = "(T,) indices" if demos.discrete else f"(T, {demos.act_dim})"
            want = "(T,) indices" if discrete else f"(T, {act_dim})"
            raise ValueError(
                f"task {ref.name!r}: demonstrations have obs (T+1, {demos.obs_dim}) and acts "
                f"{kind}, but the env has obs (T+1, {obs_dim}) and acts {want}"
            )
        if ref.env is None and demos.task != ref.name:
            raise ValueError(
                f"demonstrations are of task {demos.task!r} but {ref.name!r} was expected"
            )
        for i, traj in enumerate(demos):
            if not (np.all(np.isfinite(traj.obs)) and np.all(np.isfinite(traj.acts))):
                raise ValueError(f"task {ref.name!r}: demonstration {i} contains NaN or inf")
            if discrete and (traj.acts.min() < 0 or traj.acts.max() >= act_dim):
                raise ValueError(
                    f"task {ref.name!r}: demonstration {i} has action indices outside "
                    f"[0, {act_dim})"
                )

    def normalize_actions(self, act: np.ndarray) -> np.ndarray:
        """Env actions → [-1, 1] (Box) or one-hot vectors (Discrete)."""
        if self.discrete:
            idx = np.asarray(act, np.int64).reshape(-1)
            return np.eye(self.act_dim, dtype=np.float32)[idx]
        act = np.asarray(act, np.float32)
        mid = (self.act_high + self.act_low) / 2
        half = (self.act_high - self.act_low) / 2
        return np.clip((act - mid) / half, -1.0, 1.0).astype(np.float32)

    def env_actions(self, act: np.ndarray) -> np.ndarray:
        """Normalized (padded) actions → env actions: the first act_dim dims, clipped and
        rescaled (Box), or the index of the largest of them (Discrete)."""
        return self.env_action_map()(act)

    def env_action_map(self) -> functools.partial[np.ndarray]:
        """`env_actions` as a picklable function (a rollout's `Actor`)."""
        return functools.partial(
            _env_actions,
            act_dim=self.act_dim,
            low=self.act_low,
            high=self.act_high,
            discrete=self.discrete,
        )


def _env_actions(
    act: np.ndarray, *, act_dim: int, low: np.ndarray, high: np.ndarray, discrete: bool
) -> np.ndarray:
    """`TaskSlot.env_actions` of a task with these action bounds."""
    if discrete:
        return np.argmax(act[..., :act_dim], axis=-1)
    a = np.clip(act[..., :act_dim], -1.0, 1.0)
    mid = (high + low) / 2
    half = (high - low) / 2
    return (mid + a * half).astype(np.float32)


class TaskSet:
    """The tasks an agent knows, laid out on one zero-padded network input.

    States of every task are normalized by their own demonstrations' mean and std, then
    padded to the largest state size (`max_obs`); actions are padded to the largest action
    size (`max_act`) and masked per task. Each task's demonstrations are encoded once into
    a Rust `ReplayBuffer` of network-ready (state, action) pairs with their step index `t`.

    Args:
        seed: the agent's seed (demonstration buffers are seeded from it).
        obs_norm_epsilon: added to the demonstrations' state variance before normalizing.
        obs_clip: normalized states are clipped to ±obs_clip.
        allow_discrete: whether Discrete tasks are accepted (all tasks share one kind).
    """

    def __init__(
        self, *, seed: int, obs_norm_epsilon: float, obs_clip: float, allow_discrete: bool
    ) -> None:
        self.seed = seed
        self.obs_norm_epsilon = obs_norm_epsilon
        self.obs_clip = obs_clip
        self.allow_discrete = allow_discrete
        self.slots: list[TaskSlot] = []
        self.max_obs = 0
        self.max_act = 0
        self.masks: list[torch.Tensor] = []

    def __len__(self) -> int:
        return len(self.slots)

    def __iter__(self) -> Iterator[TaskSlot]:
        return iter(self.slots)

    def __getitem__(self, c: int) -> TaskSlot:
        return self.slots[c]

    @property
    def discrete(self) -> bool:
        """Whether the tasks have Discrete actions (one-hot, categorical policy)."""
        return bool(self.slots) and self.slots[0].discrete

    def add(self, task: Any, demos: Demonstrations) -> TaskSlot:
        """Adds a task (validated against its demonstrations) and re-lays the padding."""
        slot = TaskSlot.create(len(self.slots), task, demos, allow_discrete=self.allow_discrete)
        if self.slots and slot.discrete != self.discrete:
            raise ValueError(
                f"task {slot.ref.name!r} has {'Discrete' if slot.discrete else 'Box'} actions "
                f"but {self.slots[0].ref.name!r} has "
                f"{'Discrete' if self.discrete else 'Box'} ones; one agent's tasks share a kind"
            )
        self.slots.append(slot)
        self.max_obs = max(self.max_obs, slot.obs_dim)
        self.max_act = max(self.max_act, slot.act_dim)
        self.refresh()
        return slot

    def refresh(self) -> None:
        """Layouts, normalizers and demo buffers for the current padded sizes."""
        specs = [TaskSpec(s.obs_dim, s.act_dim) for s in self.slots]
        self.state_layout = FeatureLayout(specs, include_action=False)
        self.action_layout = FeatureLayout(
            [TaskSpec(s.act_dim, 1) for s in self.slots], include_action=False
        )
        for s in self.slots:
            if s.demos is None:
                s.obs_rms = self._bounds_rms(s)
                continue
            obs = np.concatenate([t.obs for t in s.demos]).astype(np.float32)
            padded = np.zeros((len(obs), self.max_obs), np.float32)
            padded[:, : s.obs_dim] = obs
            s.obs_rms = RunningMeanStd((self.max_obs,))
            s.obs_rms.update(padded)
            rng_state = s.buffer.get_rng_state() if s.buffer is not None else None
            s.buffer = self.demo_buffer(s)
            if rng_state is not None:
                s.buffer.set_rng_state(rng_state)
        self.masks = [torch.zeros(self.max_act) for _ in self.slots]
        for m, s in zip(self.masks, self.slots, strict=True):
            m[: s.act_dim] = 1.0

    def _bounds_rms(self, s: TaskSlot) -> RunningMeanStd:
        """Statistics of an `ENV_ONLY` task from its observation space's finite bounds."""
        assert s.obs_bounds is not None
        low, high = s.obs_bounds
        finite = np.isfinite(low) & np.isfinite(high) & (high > low)
        mean = np.zeros(self.max_obs)
        var = np.ones(self.max_obs) - self.obs_norm_epsilon
        lo, hi = np.where(finite, low, -1.0), np.where(finite, high, 1.0)
        mean[: s.obs_dim] = np.where(finite, (lo + hi) / 2, 0.0)
        var[: s.obs_dim] = ((hi - lo) / 2) ** 2 - self.obs_norm_epsilon
        rms = RunningMeanStd((self.max_obs,))
        state = {"shape": [self.max_obs], "mean": mean, "var": np.maximum(var, 0.0), "count": 1.0}
        rms.load_state_dict(state)
        return rms

    def demo_buffer(
        self, s: TaskSlot, demos: Demonstrations | None = None, *, seed: int | None = None
    ) -> ReplayBuffer:
        """Demonstrations (default: task s's own) encoded once as task s's network-ready
        states and actions; `seed`: the buffer's sampling seed (default: the task's)."""
        demos = s.demos if demos is None else demos
        assert demos is not None
        if seed is None:
            seed = self.seed * 1009 + 17 + s.index
        buf = ReplayBuffer(demos.n_transitions, self.max_obs, self.max_act, seed=seed)
        for i, traj in enumerate(demos):
            x = self.encode(traj.obs, s.index)
            a = np.zeros((len(traj), self.max_act), np.float32)
            a[:, : s.act_dim] = s.normalize_actions(np.asarray(traj.acts))
            done = np.zeros(len(traj), np.float32)
            done[-1] = float(traj.terminal)
            buf.add(x[:-1], a, 0.0, x[1:], done, episode=i, t=np.arange(len(traj)), task=s.index)
        return buf

    def encode(self, raw: np.ndarray, c: int) -> np.ndarray:
        """Raw states of task c → normalized, zero-padded network inputs (Rust, one pass)."""
        return self.encoder(c)(np.asarray(raw, np.float32))

    def encoder(self, c: int) -> functools.partial[np.ndarray]:
        """`encode` of task c as a picklable function of the raw states (a rollout's
        `Actor`): the statistics as they are now."""
        return functools.partial(
            build_inputs,
            task=c,
            layout=self.state_layout,
            obs_rms=self.slots[c].obs_rms,
            epsilon=self.obs_norm_epsilon,
            clip=self.obs_clip,
        )

    def encode_actions(self, a: np.ndarray, c: int) -> np.ndarray:
        """Normalized actions of task c → clipped, padded action features."""
        a = np.clip(a, -1.0, 1.0).astype(np.float32)
        return build_inputs(a, task=c, layout=self.action_layout)

    def index(self, task: Any) -> int:
        """A task's index from its index, name, mapping or env (named `ValueError`)."""
        if isinstance(task, int | np.integer) and not isinstance(task, bool):
            if not 0 <= int(task) < len(self.slots):
                raise ValueError(
                    f"task index {task} out of range: the agent knows {len(self.slots)} task(s)"
                )
            return int(task)
        ref = as_task_ref(task)
        for s in self.slots:
            if s.ref == ref or (isinstance(task, str) and s.ref.name == task):
                return s.index
        raise ValueError(
            f"unknown task {task!r}; the agent knows {[s.ref.name for s in self.slots]}"
        )
