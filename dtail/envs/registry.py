"""The task registry: one frozen `TaskEntry` per short name, and the env constructors.

Every env that `make_env` returns is, from the inside out:

1. the source env built by the entry's factory with gymnasium's ``make`` (so it carries
   gymnasium's ``PassiveEnvChecker`` / ``OrderEnforcing`` and a ``TimeLimit`` at the entry's
   horizon, and a spec that ``env.spec.make()`` can rebuild);
2. `PhysicsOverrides` — the entry's variant overrides merged with the caller's, recorded as
   ``env.get_wrapper_attr("physics")``;
3. `EpisodeSuccess` — ``info["is_success"]`` at the end of every episode;
4. `FirstResetSeed` — ``seed`` is used by the first unseeded ``reset()``.

Meta-World, gymnasium-robotics and MuJoCo are imported only when an entry that needs them
is built (Meta-World's task names are read on the first lookup of a name that is not a
classic-control, Adroit or variant name).
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import numbers
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import gymnasium as gym
from gymnasium.envs.registration import EnvSpec

from dtail.envs.physics import Physics, PhysicsOverrides, merge_physics
from dtail.envs.success import (
    CosineAboveForLastSteps,
    EpisodeSuccess,
    InfoFlagCount,
    InfoFlagEver,
    SuccessRule,
    SurvivesSteps,
    Terminates,
    TrajectoryLike,
    check_trajectory,
)
from dtail.envs.wrappers import FirstResetSeed

__all__ = [
    "TaskEntry",
    "TaskInfo",
    "env_spec",
    "get_task",
    "is_success",
    "list_tasks",
    "make_env",
    "make_vec_env",
    "task_names",
]

#: ``factory(*, seed, max_episode_steps, **kwargs)`` → the time-limited source env.
Factory = Callable[..., gym.Env[Any, Any]]


@dataclass(frozen=True)
class TaskEntry:
    """A registered task: how to build it, its horizon and its success rule.

    Attributes:
        name: the short dtail name, e.g. ``"window-open"``.
        source: where the env comes from, in words (``"gymnasium Pendulum-v1"``).
        horizon: episode length enforced by ``TimeLimit``.
        success: the episode success rule (DESIGN.md §3).
        factory: ``factory(*, seed, max_episode_steps, **kwargs)`` builds the source env.
        mujoco: whether the env is MuJoCo-based (only those accept physics overrides).
        physics: the overrides that define a domain-shift variant (``{}`` otherwise).
        variant_of: the entry this variant modifies, or ``None``.
    """

    name: str
    source: str
    horizon: int
    success: SuccessRule
    factory: Factory = field(repr=False)
    mujoco: bool = False
    physics: dict[str, dict[str, Any]] = field(default_factory=dict, hash=False)
    variant_of: str | None = None

    def info(self) -> TaskInfo:
        """The public description of this entry."""
        return TaskInfo(
            name=self.name,
            source=self.source,
            horizon=self.horizon,
            success=self.success.description,
            physics=merge_physics(self.physics, None),
            variant_of=self.variant_of,
        )


@dataclass(frozen=True)
class TaskInfo:
    """What `list_tasks` reports about a task.

    ``observation_space`` and ``action_space`` are read from a freshly built env the first
    time they are asked for (building a Meta-World env takes about a second), then cached.
    """

    name: str
    source: str
    horizon: int
    success: str
    physics: dict[str, dict[str, Any]] = field(default_factory=dict, hash=False)
    variant_of: str | None = None

    @property
    def observation_space(self) -> gym.Space[Any]:
        """The observation space of ``make_env(name)``."""
        return _spaces(self.variant_of or self.name)[0]

    @property
    def action_space(self) -> gym.Space[Any]:
        """The action space of ``make_env(name)``."""
        return _spaces(self.variant_of or self.name)[1]


# ---------------------------------------------------------------------------------- factories


def _make_gymnasium(
    env_id: str | EnvSpec, *, seed: int | None, max_episode_steps: int, **kwargs: Any
) -> gym.Env[Any, Any]:
    """A gymnasium env (registered id or spec), time-limited at ``max_episode_steps``."""
    del seed  # seeded by the first reset (FirstResetSeed)
    return gym.make(env_id, max_episode_steps=max_episode_steps, **kwargs)


def _make_adroit(
    env_id: str, *, seed: int | None, max_episode_steps: int, **kwargs: Any
) -> gym.Env[Any, Any]:
    """A gymnasium-robotics Adroit env (imports and registers gymnasium_robotics first)."""
    import gymnasium_robotics

    gym.register_envs(gymnasium_robotics)
    return _make_gymnasium(env_id, seed=seed, max_episode_steps=max_episode_steps, **kwargs)


def _make_metaworld(
    name: str, env_name: str, *, seed: int | None, max_episode_steps: int, **kwargs: Any
) -> gym.Env[Any, Any]:
    """A Meta-World v3 task built MT1-style by `dtail.envs.meta_world.make_mt1_env`."""
    spec = EnvSpec(
        id=f"dtail/{name}",
        entry_point="dtail.envs.meta_world:make_mt1_env",
        kwargs={"env_name": env_name, "seed": seed},
    )
    return gym.make(spec, max_episode_steps=max_episode_steps, **kwargs)


_CARTPOLE_CONTINUOUS = EnvSpec(
    id="dtail/cartpole-continuous",
    entry_point="dtail.envs.cartpole:CartPoleContinuousEnv",
    reward_threshold=475.0,
)

# ----------------------------------------------------------------------------------- entries

_CARTPOLE_SUCCESS = SurvivesSteps(steps=500)
_ADROIT_SUCCESS = InfoFlagCount(key="success", min_steps=25)

_CLASSIC: tuple[TaskEntry, ...] = (
    TaskEntry(
        name="pendulum",
        source="gymnasium Pendulum-v1",
        horizon=200,
        success=CosineAboveForLastSteps(threshold=0.9, steps=50),
        factory=functools.partial(_make_gymnasium, "Pendulum-v1"),
    ),
    TaskEntry(
        name="cartpole",
        source="gymnasium CartPole-v1",
        horizon=500,
        success=_CARTPOLE_SUCCESS,
        factory=functools.partial(_make_gymnasium, "CartPole-v1"),
    ),
    TaskEntry(
        name="cartpole-continuous",
        source="gymnasium CartPole-v1 physics, Box(1) action, force = 10·clip(a, -1, 1)",
        horizon=500,
        success=_CARTPOLE_SUCCESS,
        factory=functools.partial(_make_gymnasium, _CARTPOLE_CONTINUOUS),
    ),
    TaskEntry(
        name="acrobot",
        source="gymnasium Acrobot-v1",
        horizon=500,
        success=Terminates(),
        factory=functools.partial(_make_gymnasium, "Acrobot-v1"),
    ),
)

_ADROIT: tuple[TaskEntry, ...] = (
    TaskEntry(
        name="door",
        source="gymnasium-robotics AdroitHandDoor-v1",
        horizon=200,
        success=_ADROIT_SUCCESS,
        factory=functools.partial(_make_adroit, "AdroitHandDoor-v1"),
        mujoco=True,
    ),
    TaskEntry(
        name="hammer",
        source="gymnasium-robotics AdroitHandHammer-v1",
        horizon=200,
        success=_ADROIT_SUCCESS,
        factory=functools.partial(_make_adroit, "AdroitHandHammer-v1"),
        mujoco=True,
    ),
)


def _variant(base: TaskEntry, name: str, physics: Physics, what: str) -> TaskEntry:
    return dataclasses.replace(
        base,
        name=name,
        source=f"{base.source} with {what}",
        physics=merge_physics(physics, None),
        variant_of=base.name,
    )


_VARIANTS: tuple[TaskEntry, ...] = (
    # The three geoms of body "door" (the door leaf: its box panel and the two cylinders
    # along its edges); the frame posts and the latch (handle) keep theirs. docs/envs.md.
    _variant(
        _ADROIT[0],
        "door-friction4",
        {"geom_friction": {"body:door": [4.0, 4.0, 4.0]}},
        "door-leaf geom friction [4, 4, 4]",
    ),
    _variant(
        _ADROIT[1],
        "hammer-mass1",
        {"body_mass": {"Object": 1.0}},
        "hammer (body Object) mass 1.0 instead of 0.253442",
    ),
)

#: Entries known without importing Meta-World.
_CORE: dict[str, TaskEntry] = {entry.name: entry for entry in (*_CLASSIC, *_ADROIT, *_VARIANTS)}


def _metaworld_entries() -> tuple[TaskEntry, ...]:
    from dtail.envs.meta_world import v3_env_names

    success = InfoFlagEver(key="success")
    return tuple(
        TaskEntry(
            name=name,
            source=f"Meta-World v3 {env_name} (MT1: 50 seeded goals, one drawn per reset)",
            horizon=500,
            success=success,
            factory=functools.partial(_make_metaworld, name, env_name),
            mujoco=True,
        )
        for name, env_name in v3_env_names().items()
    )


@functools.cache
def _registry() -> dict[str, TaskEntry]:
    entries = (*_CLASSIC, *_metaworld_entries(), *_ADROIT, *_VARIANTS)
    registry = {entry.name: entry for entry in entries}
    if len(registry) != len(entries):
        raise RuntimeError("dtail.envs: two registry entries share a name")
    return registry


# ----------------------------------------------------------------------------------- lookups


def task_names() -> list[str]:
    """Every registered task name, in registry order."""
    return list(_registry())


def get_task(name: str) -> TaskEntry:
    """The registry entry of ``name``.

    Raises:
        ValueError: unknown name; the message suggests close matches and lists all names.
    """
    entry = _CORE.get(name) or _registry().get(name)
    if entry is None:
        known = task_names()
        close = difflib.get_close_matches(str(name), known, n=3)
        hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
        raise ValueError(f"unknown env {name!r}{hint} Known: {', '.join(known)}")
    return entry


def env_spec(name: str) -> TaskEntry:
    """Alias of `get_task`: the registry entry of ``name``."""
    return get_task(name)


def list_tasks() -> list[TaskInfo]:
    """A `TaskInfo` for every registered name (spaces are built lazily, see `TaskInfo`)."""
    return [entry.info() for entry in _registry().values()]


@functools.cache
def _spaces(name: str) -> tuple[gym.Space[Any], gym.Space[Any]]:
    env = make_env(name, seed=0)
    try:
        return env.observation_space, env.action_space
    finally:
        env.close()


def is_success(name: str, trajectory: TrajectoryLike) -> bool:
    """Whether ``trajectory`` succeeded under the success rule of task ``name`` (DESIGN §3).

    Args:
        name: a registered task name.
        trajectory: anything with ``obs`` (T+1, d), ``acts`` (T rows), ``infos`` (T dicts, or
            empty where the rule reads none) and ``terminal`` (ended by termination).

    Raises:
        ValueError: unknown name, or a trajectory whose parts do not fit together.
    """
    return check_trajectory(get_task(name).success, trajectory)


# ------------------------------------------------------------------------------ constructors


def _physics_for(entry: TaskEntry, physics: Physics | None) -> dict[str, dict[str, Any]]:
    overrides = merge_physics(entry.physics, physics)
    if overrides and not entry.mujoco:
        raise ValueError(
            f"physics overrides apply to MuJoCo envs only; {entry.name!r} ({entry.source}) "
            f"is not one, got physics={dict(physics or {})!r}"
        )
    return overrides


def make_env(
    name: str, *, seed: int | None = None, physics: Physics | None = None, **kwargs: Any
) -> gym.Env[Any, Any]:
    """Build the registered env ``name`` (see the module docstring for its wrappers).

    Args:
        name: a registered task name (`task_names`).
        seed: seeds the first unseeded ``reset()``, the action and observation spaces and,
            for Meta-World, the draw of the task's 50 goals. ``None``: unseeded.
        physics: MuJoCo overrides ``{"body_mass" | "geom_friction" | "dof_damping":
            {name: value}}`` applied on top of the entry's own (`dtail.envs.physics`).
        **kwargs: passed to the source env (e.g. ``render_mode="rgb_array"``).

    Raises:
        ValueError: unknown name, unknown override kind or MuJoCo name, bad override value,
            or overrides for a non-MuJoCo env.
    """
    entry = get_task(name)
    overrides = _physics_for(entry, physics)
    env = entry.factory(seed=seed, max_episode_steps=entry.horizon, **kwargs)
    try:
        env = PhysicsOverrides(env, physics=overrides)
    except Exception:
        env.close()
        raise
    env = FirstResetSeed(EpisodeSuccess(env, task=name), seed=seed)
    if seed is not None:
        env.action_space.seed(seed)
        env.observation_space.seed(seed)
    return env


def make_vec_env(
    name: str,
    n_envs: int,
    *,
    seed: int,
    physics: Physics | None = None,
    vectorization: Literal["sync", "subproc"] = "sync",
    **kwargs: Any,
) -> gym.vector.VectorEnv[Any, Any, Any]:
    """``n_envs`` copies of ``make_env(name, ...)`` in a gymnasium vector env.

    Sub-env ``i`` is built with ``seed + i``, so an unseeded first ``reset()`` of the vector
    env is reproducible (a seeded ``reset(seed=s)`` seeds sub-env i with s + i, as gymnasium
    does).

    Args:
        name: a registered task name.
        n_envs: number of sub-envs (≥ 1).
        seed: base seed.
        physics: overrides applied to every sub-env, as in `make_env`.
        vectorization: ``"sync"`` (`gymnasium.vector.SyncVectorEnv`, one process) or
            ``"subproc"`` (`gymnasium.vector.AsyncVectorEnv`, one process per sub-env).
        **kwargs: passed to `make_env`.
    """
    if isinstance(n_envs, bool) or not isinstance(n_envs, numbers.Integral) or n_envs < 1:
        raise ValueError(f"n_envs must be a positive int, got {n_envs!r}")
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise ValueError(f"seed must be an int, got {seed!r}")
    n_envs, seed = int(n_envs), int(seed)
    _physics_for(get_task(name), physics)  # fail here rather than inside a sub-process
    env_fns = [
        functools.partial(make_env, name, seed=seed + i, physics=physics, **kwargs)
        for i in range(n_envs)
    ]
    if vectorization == "sync":
        return gym.vector.SyncVectorEnv(env_fns)
    if vectorization == "subproc":
        return gym.vector.AsyncVectorEnv(env_fns)
    raise ValueError(f"vectorization must be 'sync' or 'subproc', got {vectorization!r}")
