"""Zero-padded, shared observation and action spaces, so one SB3 model can act in many tasks.

Tasks of different sizes (DESIGN.md §4: Pendulum 3 / Box(1) and CartPole 4 / Box(1); Door
39 / Box(28) and Hammer 46 / Box(26)) share one network when every task is seen through the
same spaces:

- observations are the native observation followed by zeros up to ``obs_dim`` and,
  optionally, a one-hot task id of length ``n_tasks``;
- actions live in ``Box(-1, 1, (act_dim,))``; a task reads its first ``native`` dims, clips
  them to [-1, 1] and rescales them linearly to its own ``[low, high]``. The remaining
  (padding) action dims are ignored, i.e. masked for that task.

`PaddedTaskEnv` applies this to one gymnasium env; `pad_observation` and `native_action` are
the same maps for arrays (used by `dtail.baselines.PPOFineTune.predict`). Only Box action
spaces are supported: a Discrete task raises, pointing at its continuous variant.
"""

from __future__ import annotations

import numbers
from collections.abc import Callable, Sequence
from typing import Any, Literal, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import RecordConstructorArgs
from numpy.typing import NDArray
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv

from dtail.envs import make_env
from dtail.envs.physics import Physics

__all__ = [
    "PaddedTaskEnv",
    "make_padded_vec_env",
    "native_action",
    "pad_observation",
    "padded_spaces",
]

#: Continuous variants of the discrete tasks, suggested in the error for a Discrete task.
_CONTINUOUS_VARIANTS = {"cartpole": "cartpole-continuous"}


def _check_dim(value: Any, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise ValueError(f"{name} must be a positive int, got {value!r}")
    return int(value)


def _task_label(env: gym.Env[Any, Any], task: str | None) -> str:
    if task is not None:
        return repr(task)
    spec = getattr(env.unwrapped, "spec", None) or getattr(env, "spec", None)
    return repr(spec.id) if spec is not None else type(env.unwrapped).__name__


def _check_box_action_space(space: gym.Space[Any], label: str) -> spaces.Box:
    """``space`` as a 1-D Box with finite bounds, or a ValueError naming the task."""
    if isinstance(space, spaces.Discrete):
        name = label.strip("'\"")
        variant = _CONTINUOUS_VARIANTS.get(name)
        hint = (
            f"; use its continuous variant {variant!r} instead"
            if variant
            else "; use a task with a continuous (Box) action space, e.g. 'cartpole-continuous'"
        )
        raise ValueError(
            f"task {label} has a Discrete({space.n}) action space; padded spaces support "
            f"Box action spaces only{hint}"
        )
    if not isinstance(space, spaces.Box) or len(space.shape) != 1:
        raise ValueError(
            f"task {label} must have a 1-D Box action space for padding, got {space!r}"
        )
    if not (np.isfinite(space.low).all() and np.isfinite(space.high).all()):
        raise ValueError(
            f"task {label} has an action space with infinite bounds {space!r}; rescaling "
            "from [-1, 1] needs finite low and high"
        )
    return space


def _check_box_observation_space(space: gym.Space[Any], label: str) -> spaces.Box:
    if not isinstance(space, spaces.Box) or len(space.shape) != 1:
        raise ValueError(
            f"task {label} must have a 1-D Box observation space for padding, got {space!r}"
        )
    return space


def pad_observation(
    obs: Any,
    *,
    obs_dim: int,
    task_index: int | None = None,
    n_tasks: int | None = None,
) -> NDArray[np.float32]:
    """Zero-pad native observation(s) to ``obs_dim`` and append a one-hot task id.

    Args:
        obs: one observation ``(d,)`` or a batch ``(n, d)`` with ``d <= obs_dim``.
        obs_dim: the padded state size.
        task_index: the task id, required when ``n_tasks`` is given.
        n_tasks: length of the one-hot task id; ``None``: no task id.

    Returns:
        float32 ``(..., obs_dim)`` or ``(..., obs_dim + n_tasks)``.
    """
    x = np.asarray(obs, dtype=np.float32)
    if x.ndim not in (1, 2):
        raise ValueError(f"obs must have shape (d,) or (n, d), got {x.shape}")
    d = x.shape[-1]
    if d > obs_dim:
        raise ValueError(f"obs has {d} dims, more than obs_dim={obs_dim}")
    extra = 0 if n_tasks is None else n_tasks
    out = np.zeros((*x.shape[:-1], obs_dim + extra), dtype=np.float32)
    out[..., :d] = x
    if n_tasks is not None:
        if task_index is None or not 0 <= task_index < n_tasks:
            raise ValueError(f"task_index must lie in [0, {n_tasks}), got {task_index!r}")
        out[..., obs_dim + task_index] = 1.0
    return out


def native_action(action: Any, *, low: Any, high: Any) -> NDArray[Any]:
    """Map padded action(s) in [-1, 1] to a task's native Box ``[low, high]``.

    The first ``len(low)`` dims are kept (the rest is padding), clipped to [-1, 1] and
    rescaled linearly: -1 → low, +1 → high.

    Args:
        action: ``(act_dim,)`` or ``(n, act_dim)``.
        low: the native lower bounds ``(d,)``.
        high: the native upper bounds ``(d,)``.

    Returns:
        ``(d,)`` or ``(n, d)`` in the dtype of ``low``.
    """
    lo = np.asarray(low)
    hi = np.asarray(high)
    a = np.asarray(action, dtype=np.float64)
    d = lo.shape[-1]
    if a.ndim not in (1, 2) or a.shape[-1] < d:
        raise ValueError(f"action must have shape (act_dim,) or (n, act_dim) with act_dim >= {d}")
    a = np.clip(a[..., :d], -1.0, 1.0)
    out = lo + (a + 1.0) * 0.5 * (hi - lo)
    return np.clip(out, lo, hi).astype(lo.dtype, copy=False)


class PaddedTaskEnv(
    gym.Wrapper[NDArray[np.float32], NDArray[np.float32], Any, Any], RecordConstructorArgs
):
    """One task seen through shared, zero-padded spaces.

    Observation space: ``Box(-inf, inf, (obs_dim + (n_tasks or 0),), float32)`` — the same
    object for every task of a set (the native bounds differ between tasks, and SB3 checks
    that the spaces of a model's envs are equal). The native observation fills the first
    dims, zeros the rest up to ``obs_dim``, then the one-hot task id when ``n_tasks`` is set.

    Action space: ``Box(-1, 1, (act_dim,), float32)``. `step` keeps the first native dims,
    clips them to [-1, 1] and rescales them to the native ``[low, high]`` (`native_action`).

    Args:
        env: a gymnasium env with a 1-D Box observation space and a 1-D, finite Box action
            space.
        obs_dim: padded state size, at least the native one.
        act_dim: padded action size, at least the native one.
        task_index: the task id in the one-hot; required when ``n_tasks`` is given.
        n_tasks: the number of tasks of the one-hot id; ``None``: no task id.
        task: the task's name, used in error messages (default: the env's spec id).

    Raises:
        ValueError: a Discrete action space (suggesting the continuous variant), a non-Box
            space, infinite action bounds, a native space larger than ``obs_dim`` /
            ``act_dim``, or an inconsistent ``task_index`` / ``n_tasks``.
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        *,
        obs_dim: int,
        act_dim: int,
        task_index: int | None = None,
        n_tasks: int | None = None,
        task: str | None = None,
    ) -> None:
        RecordConstructorArgs.__init__(
            self,
            obs_dim=obs_dim,
            act_dim=act_dim,
            task_index=task_index,
            n_tasks=n_tasks,
            task=task,
        )
        gym.Wrapper.__init__(self, env)
        label = _task_label(env, task)
        self.obs_dim = _check_dim(obs_dim, "obs_dim")
        self.act_dim = _check_dim(act_dim, "act_dim")
        native_obs = _check_box_observation_space(env.observation_space, label)
        native_act = _check_box_action_space(env.action_space, label)
        self.native_obs_dim = int(native_obs.shape[0])
        self.native_act_dim = int(native_act.shape[0])
        if self.native_obs_dim > self.obs_dim:
            raise ValueError(
                f"task {label} has {self.native_obs_dim} observation dims, more than "
                f"obs_dim={self.obs_dim}"
            )
        if self.native_act_dim > self.act_dim:
            raise ValueError(
                f"task {label} has {self.native_act_dim} action dims, more than "
                f"act_dim={self.act_dim}"
            )
        if n_tasks is not None:
            n_tasks = _check_dim(n_tasks, "n_tasks")
            if (
                task_index is None
                or isinstance(task_index, bool)
                or not isinstance(task_index, numbers.Integral)
                or not 0 <= task_index < n_tasks
            ):
                raise ValueError(
                    f"task_index must be an int in [0, {n_tasks}) when n_tasks={n_tasks}, "
                    f"got {task_index!r}"
                )
            task_index = int(task_index)
        elif task_index is not None:
            raise ValueError(f"task_index={task_index!r} needs n_tasks (the one-hot length)")
        self.task_index = task_index
        self.n_tasks = n_tasks
        self.native_low = native_act.low.copy()
        self.native_high = native_act.high.copy()
        size = self.obs_dim + (n_tasks or 0)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(size,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(self.act_dim,), dtype=np.float32)

    def observation(self, obs: Any) -> NDArray[np.float32]:
        """The padded version of a native observation."""
        return pad_observation(
            obs, obs_dim=self.obs_dim, task_index=self.task_index, n_tasks=self.n_tasks
        )

    def action(self, action: Any) -> NDArray[Any]:
        """The native action for a padded action (clipped, rescaled, padding dropped)."""
        a = np.asarray(action)
        if a.shape != (self.act_dim,):
            raise ValueError(f"action must have shape ({self.act_dim},), got {a.shape}")
        return native_action(a, low=self.native_low, high=self.native_high)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        return self.observation(obs), info

    def step(
        self, action: Any
    ) -> tuple[NDArray[np.float32], SupportsFloat, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(self.action(action))
        return self.observation(obs), reward, terminated, truncated, info


def padded_spaces(task_names: Sequence[str]) -> tuple[int, int]:
    """The shared ``(obs_dim, act_dim)`` of a set of dtail tasks: the largest of each.

    Args:
        task_names: registered dtail task names (`dtail.envs.task_names`).

    Raises:
        ValueError: an empty set, an unknown name, or a task `PaddedTaskEnv` cannot wrap
            (e.g. a Discrete action space).
    """
    names = [task_names] if isinstance(task_names, str) else list(task_names)
    if not names:
        raise ValueError("task_names must name at least one task")
    obs_dim = act_dim = 0
    for name in names:
        env = make_env(name, seed=0)
        try:
            obs_space = _check_box_observation_space(env.observation_space, repr(name))
            act_space = _check_box_action_space(env.action_space, repr(name))
        finally:
            env.close()
        obs_dim = max(obs_dim, int(obs_space.shape[0]))
        act_dim = max(act_dim, int(act_space.shape[0]))
    return obs_dim, act_dim


def _padded_env_fn(
    name: str,
    *,
    seed: int,
    obs_dim: int,
    act_dim: int,
    physics: Physics | None,
    task_index: int | None,
    n_tasks: int | None,
    env_kwargs: dict[str, Any],
) -> Callable[[], gym.Env[Any, Any]]:
    def _init() -> gym.Env[Any, Any]:
        env = Monitor(make_env(name, seed=seed, physics=physics, **env_kwargs))
        return PaddedTaskEnv(
            env,
            obs_dim=obs_dim,
            act_dim=act_dim,
            task_index=task_index,
            n_tasks=n_tasks,
            task=name,
        )

    return _init


def make_padded_vec_env(
    name: str,
    n_envs: int,
    *,
    seed: int,
    obs_dim: int,
    act_dim: int,
    physics: Physics | None = None,
    task_index: int | None = None,
    n_tasks: int | None = None,
    vectorization: Literal["dummy", "subproc"] = "dummy",
    env_kwargs: dict[str, Any] | None = None,
) -> VecEnv:
    """An SB3 `VecEnv` of ``n_envs`` padded copies of the dtail task ``name``.

    Sub-env ``i`` is ``PaddedTaskEnv(Monitor(make_env(name, seed=seed + i, physics=...)))``,
    so SB3's episode statistics (``ep_rew_mean``) are the native returns and
    ``info["is_success"]`` reaches SB3's success-rate logging.

    Args:
        name: a registered dtail task name with a Box action space.
        n_envs: number of sub-envs (≥ 1).
        seed: base seed; sub-env i is seeded ``seed + i``.
        obs_dim: padded state size (`padded_spaces`).
        act_dim: padded action size.
        physics: MuJoCo overrides passed to `dtail.envs.make_env`.
        task_index: the one-hot task id (with ``n_tasks``).
        n_tasks: one-hot length; ``None``: no task id.
        vectorization: ``"dummy"`` (`DummyVecEnv`, one process) or ``"subproc"``.
        env_kwargs: extra keyword arguments of `dtail.envs.make_env`.

    Raises:
        ValueError: bad ``n_envs`` / ``seed`` / ``vectorization``, or a task the padding
            cannot wrap (checked here, before any sub-process starts).
    """
    n_envs = _check_dim(n_envs, "n_envs")
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise ValueError(f"seed must be an int, got {seed!r}")
    if vectorization not in ("dummy", "subproc"):
        raise ValueError(f"vectorization must be 'dummy' or 'subproc', got {vectorization!r}")
    fns = [
        _padded_env_fn(
            name,
            seed=int(seed) + i,
            obs_dim=obs_dim,
            act_dim=act_dim,
            physics=physics,
            task_index=task_index,
            n_tasks=n_tasks,
            env_kwargs=dict(env_kwargs or {}),
        )
        for i in range(n_envs)
    ]
    # Build one copy here so bad arguments fail in this process with a clear message.
    fns[0]().close()
    if vectorization == "dummy":
        return DummyVecEnv(fns)
    return SubprocVecEnv(fns)
