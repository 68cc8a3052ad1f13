"""Demonstration data types: `Domain`, `Trajectory` and `Demonstrations`.

All three are frozen and validated on construction, in the style of `imitation`'s data
types: a value that exists is well-formed, and a bad input raises a `ValueError` (or a
`TypeError` for a wrong kind of object) that names the field and what was expected.

Shapes (T = number of transitions of a trajectory, d_s = state size, d_a = action size):

- `obs`  ``(T+1, d_s)`` float32: the states, including the one after the last action;
- `acts` ``(T, d_a)`` float32 for continuous actions, or ``(T,)`` int64 indices for discrete;
- `rews` ``(T,)`` float32, or None where rewards were not recorded.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import KW_ONLY, dataclass, field
from typing import Any, overload

import numpy as np
from numpy.typing import NDArray

from dtail.data.buffer import ReplayBuffer

__all__ = ["Demonstrations", "Domain", "Trajectory"]

OverrideValue = float | tuple[float, ...]
"""One physics override: a number or a fixed-length vector of numbers."""


class _FrozenMap(Mapping[str, Any]):
    """An immutable, hashable mapping with string keys (used for `Domain.overrides`)."""

    __slots__ = ("_items", "_map")

    def __init__(self, items: Mapping[str, Any]) -> None:
        self._map: dict[str, Any] = dict(sorted(items.items()))
        self._items = tuple(self._map.items())

    def __getitem__(self, key: str) -> Any:
        return self._map[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._map)

    def __len__(self) -> int:
        return len(self._map)

    def __hash__(self) -> int:
        return hash(self._items)

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Mapping):
            return self._map == dict(other.items())
        return NotImplemented

    def __repr__(self) -> str:
        return repr(self._map)


def _freeze_value(value: Any, where: str) -> OverrideValue:
    if isinstance(value, bool | np.bool_):
        raise TypeError(f"{where} must be a number or a sequence of numbers, got a bool")
    if isinstance(value, int | float | np.integer | np.floating):
        v = float(value)
        if not math.isfinite(v):
            raise ValueError(f"{where} must be finite, got {v}")
        return v
    if isinstance(value, np.ndarray | list | tuple):
        arr = np.asarray(value)
        if arr.ndim != 1 or arr.size == 0 or arr.dtype.kind not in "iuf":
            raise ValueError(
                f"{where} must be a number or a non-empty 1-D sequence of numbers, got {value!r}"
            )
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{where} must be finite, got {value!r}")
        return tuple(float(x) for x in arr)
    raise TypeError(
        f"{where} must be a number or a sequence of numbers, got {type(value).__name__}"
    )


def _freeze_overrides(overrides: Mapping[str, Mapping[str, Any]]) -> _FrozenMap:
    if not isinstance(overrides, Mapping):
        raise TypeError(
            "Domain.overrides must be a mapping kind -> {name: value}, e.g. "
            f"{{'body_mass': {{'Object': 1.0}}}}, got {type(overrides).__name__}"
        )
    frozen: dict[str, _FrozenMap] = {}
    for kind, by_name in overrides.items():
        if not isinstance(kind, str) or not kind:
            raise TypeError(f"Domain.overrides keys must be non-empty strings, got {kind!r}")
        if not isinstance(by_name, Mapping):
            raise TypeError(
                f"Domain.overrides[{kind!r}] must be a mapping name -> value, "
                f"got {type(by_name).__name__}"
            )
        items: dict[str, OverrideValue] = {}
        for name, value in by_name.items():
            if not isinstance(name, str) or not name:
                raise TypeError(
                    f"Domain.overrides[{kind!r}] keys must be non-empty strings, got {name!r}"
                )
            items[name] = _freeze_value(value, f"Domain.overrides[{kind!r}][{name!r}]")
        frozen[kind] = _FrozenMap(items)
    return _FrozenMap(frozen)


@dataclass(frozen=True)
class Domain:
    """A domain: a name and the physics overrides that make it differ from the default env.

    Args:
        name: short name of the domain, e.g. ``"default"`` or ``"heavy-object"``.
        overrides: nested mapping ``kind -> {MuJoCo name -> value}``, e.g.
            ``{"body_mass": {"Object": 1.0}}`` or ``{"geom_friction": {"door": [4, 4, 4]}}``.
            Stored immutably (vectors become tuples of floats); the domain is hashable.
            Which kinds and names are valid is checked by the environment that applies them.
    """

    name: str = "default"
    overrides: Mapping[str, Mapping[str, OverrideValue]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"Domain.name must be a non-empty string, got {self.name!r}")
        object.__setattr__(self, "overrides", _freeze_overrides(self.overrides))

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able dict ``{"name": ..., "overrides": {...}}`` (vectors as lists)."""
        return {
            "name": self.name,
            "overrides": {
                kind: {n: list(v) if isinstance(v, tuple) else v for n, v in by_name.items()}
                for kind, by_name in self.overrides.items()
            },
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Domain:
        """Inverse of `to_dict`."""
        if not isinstance(d, Mapping) or "name" not in d:
            raise ValueError(f"a domain must be a mapping with a 'name', got {d!r}")
        return cls(name=d["name"], overrides=d.get("overrides", {}))

    def __str__(self) -> str:
        if not self.overrides:
            return self.name
        return f"{self.name} {self.to_dict()['overrides']}"


def _as_real_array(x: Any, name: str) -> NDArray[Any]:
    if x is None:
        raise TypeError(f"{name} is required, got None")
    arr = np.asarray(x)
    if arr.dtype.kind not in "biuf":
        raise TypeError(f"{name} must hold real numbers, got dtype {arr.dtype}")
    return arr


def _check_finite(arr: NDArray[Any], name: str) -> None:
    if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        where = tuple(int(i) for i in bad)
        raise ValueError(f"{name} must be finite, got {arr[tuple(bad)]} at index {where}")


def _as_f32(arr: NDArray[Any], name: str) -> NDArray[np.float32]:
    """A read-only float32 copy of `arr`, which must be finite and within float32 range."""
    _check_finite(arr, name)
    with np.errstate(over="ignore"):
        out = np.array(arr, dtype=np.float32, order="C")
    if not np.all(np.isfinite(out)):
        big = float(np.max(np.abs(arr)))
        raise ValueError(f"{name} must be finite as float32, got a value of magnitude {big:.3g}")
    return _readonly(out)


def _readonly(arr: NDArray[Any]) -> NDArray[Any]:
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, kw_only=True, eq=False)
class Trajectory:
    """One episode of a demonstrator: T transitions.

    Arrays are copied on construction, converted to the dtypes below and made read-only.

    Args:
        obs: ``(T+1, d_s)`` states (stored float32), including the final one; T >= 1.
        acts: ``(T, d_a)`` continuous actions (stored float32), or ``(T,)`` integer indices
            (stored int64, >= 0) for a discrete action space.
        rews: ``(T,)`` rewards (stored float32), or None.
        infos: per-step info dicts (the info returned with each transition), either empty
            or exactly T of them.
        terminal: True if the episode ended by termination (not truncation / time limit).
        task: name of the task, e.g. ``"pendulum"`` or ``"door"``.
        domain: the domain the episode was collected in.
        success: whether the episode met the task's success test.

    Equality is identity (arrays make value equality ambiguous); compare fields instead.
    """

    obs: NDArray[np.float32]
    acts: NDArray[np.float32] | NDArray[np.int64]
    rews: NDArray[np.float32] | None = None
    infos: tuple[dict[str, Any], ...] = ()
    terminal: bool = False
    task: str
    domain: Domain = field(default_factory=Domain)
    success: bool = False

    def __post_init__(self) -> None:
        obs = _as_real_array(self.obs, "obs")
        if obs.ndim != 2 or obs.shape[0] < 2 or obs.shape[1] < 1:
            raise ValueError(
                f"obs must have shape (T+1, d_s) with T >= 1 and d_s >= 1, got {obs.shape}"
            )
        obs = _as_f32(obs, "obs")
        n = obs.shape[0] - 1

        acts = _as_real_array(self.acts, "acts")
        if acts.ndim == 1 and acts.dtype.kind in "iu":
            if acts.shape != (n,):
                raise ValueError(
                    f"discrete acts must have shape (T,) with T = len(obs) - 1 = {n}, "
                    f"got {acts.shape}"
                )
            if acts.size and acts.min() < 0:
                raise ValueError(
                    f"discrete acts must be action indices >= 0, got {int(acts.min())}"
                )
            acts = _readonly(np.array(acts, dtype=np.int64, order="C"))
        else:
            if acts.ndim == 1:
                raise ValueError(
                    f"acts must have shape (T, d_a) with T = len(obs) - 1 = {n}, got "
                    f"{acts.shape} of dtype {acts.dtype} (continuous actions need a column "
                    "axis, e.g. acts.reshape(-1, 1); discrete actions need an integer dtype)"
                )
            if acts.ndim != 2 or acts.shape[0] != n or acts.shape[1] < 1:
                raise ValueError(
                    f"acts must have shape (T, d_a) with T = len(obs) - 1 = {n}, got {acts.shape}"
                )
            acts = _as_f32(acts, "acts")

        rews = self.rews
        if rews is not None:
            rews = _as_real_array(rews, "rews")
            if rews.shape != (n,):
                raise ValueError(
                    f"rews must have shape (T,) with T = len(obs) - 1 = {n}, got {rews.shape}"
                )
            rews = _as_f32(rews, "rews")

        if isinstance(self.infos, Mapping) or not isinstance(self.infos, Sequence):
            raise TypeError(
                f"infos must be a sequence of per-step dicts, got {type(self.infos).__name__}"
            )
        infos = tuple(self.infos)
        if len(infos) not in (0, n):
            raise ValueError(
                f"infos must be empty or hold T = len(obs) - 1 = {n} dicts, got {len(infos)}"
            )
        for i, info in enumerate(infos):
            if not isinstance(info, Mapping):
                raise TypeError(f"infos[{i}] must be a dict, got {type(info).__name__}")
        infos = tuple(dict(info) for info in infos)

        for name in ("terminal", "success"):
            value = getattr(self, name)
            if not isinstance(value, bool | np.bool_):
                raise TypeError(f"{name} must be a bool, got {type(value).__name__}")
            object.__setattr__(self, name, bool(value))
        if not isinstance(self.task, str) or not self.task:
            raise ValueError(f"task must be a non-empty string, got {self.task!r}")
        if not isinstance(self.domain, Domain):
            raise TypeError(f"domain must be a Domain, got {type(self.domain).__name__}")

        object.__setattr__(self, "obs", obs)
        object.__setattr__(self, "acts", acts)
        object.__setattr__(self, "rews", rews)
        object.__setattr__(self, "infos", infos)

    def __len__(self) -> int:
        """T, the number of transitions."""
        return int(self.acts.shape[0])

    def __repr__(self) -> str:
        return (
            f"Trajectory(task={self.task!r}, domain={self.domain.name!r}, T={len(self)}, "
            f"obs_dim={self.obs_dim}, act_dim={self.act_dim}, discrete={self.discrete}, "
            f"terminal={self.terminal}, success={self.success}, ret={self.ret})"
        )

    @property
    def discrete(self) -> bool:
        """True for integer action indices ``(T,)``."""
        return self.acts.ndim == 1

    @property
    def obs_dim(self) -> int:
        """d_s."""
        return int(self.obs.shape[1])

    @property
    def act_dim(self) -> int:
        """d_a for continuous actions; 1 for discrete (one index column)."""
        return 1 if self.discrete else int(self.acts.shape[1])

    @property
    def ret(self) -> float | None:
        """Undiscounted return (sum of `rews`, accumulated in float64), or None."""
        if self.rews is None:
            return None
        return float(np.sum(self.rews, dtype=np.float64))


def _now_iso() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def _dtail_version() -> str:
    import dtail  # late: dtail/__init__ imports this module before defining __version__

    return str(dtail.__version__)


def _json_copy(value: Any, name: str) -> Any:
    try:
        return json.loads(json.dumps(value, allow_nan=False))
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name} must be JSON-able (finite numbers, str keys): {e}") from e


@dataclass(frozen=True, eq=False)
class Demonstrations(Sequence[Trajectory]):
    """Trajectories of one task in one domain, with where they came from.

    A frozen sequence: `len`, indexing (a slice gives `Demonstrations` with the same
    metadata) and iteration over the `Trajectory` items.

    Args:
        trajectories: the episodes (at least one), all of the same task, domain, state size,
            action size and action kind.
        expert: kind of demonstrator, e.g. ``"ppo"``, ``"scripted"``, ``"mpc"``, ``"human"``.
        seed: seed of the collection (None where unknown, e.g. human data).
        env_spec: JSON-able description of the env, e.g. ``{"env_id": ..., "horizon": 200,
            "obs_dim": 3, "act_dim": 1, "discrete": False, "n_actions": None}``. Where it
            holds ``obs_dim``, ``act_dim`` or ``discrete`` they must match the trajectories.
        dtail_version: version of dtail that collected them (default: this one).
        created: ISO-8601 creation time (default: now, UTC).
    """

    trajectories: tuple[Trajectory, ...]
    _: KW_ONLY
    expert: str
    seed: int | None = None
    env_spec: Mapping[str, Any] = field(default_factory=dict)
    dtail_version: str = field(default_factory=_dtail_version)
    created: str = field(default_factory=_now_iso)

    def __post_init__(self) -> None:
        if isinstance(self.trajectories, Trajectory) or not isinstance(
            self.trajectories, Sequence | Iterator | tuple | list
        ):
            raise TypeError(
                "trajectories must be a sequence of Trajectory, got "
                f"{type(self.trajectories).__name__}"
            )
        trajs = tuple(self.trajectories)
        if not trajs:
            raise ValueError("Demonstrations need at least one trajectory, got none")
        for i, traj in enumerate(trajs):
            if not isinstance(traj, Trajectory):
                raise TypeError(
                    f"trajectories[{i}] must be a Trajectory, got {type(traj).__name__}"
                )
        first = trajs[0]
        for i, traj in enumerate(trajs[1:], start=1):
            if traj.task != first.task:
                raise ValueError(
                    f"trajectories[{i}] is of task {traj.task!r} but trajectories[0] of "
                    f"{first.task!r}; Demonstrations hold one task"
                )
            if traj.domain != first.domain:
                raise ValueError(
                    f"trajectories[{i}] is of domain {traj.domain} but trajectories[0] of "
                    f"{first.domain}; Demonstrations hold one domain"
                )
            if traj.obs_dim != first.obs_dim:
                raise ValueError(
                    f"trajectories[{i}] has obs of shape (T+1, {traj.obs_dim}) but "
                    f"trajectories[0] has (T+1, {first.obs_dim})"
                )
            if traj.discrete != first.discrete:
                kinds = {True: "discrete (T,)", False: "continuous (T, d_a)"}
                raise ValueError(
                    f"trajectories[{i}] has {kinds[traj.discrete]} actions but "
                    f"trajectories[0] has {kinds[first.discrete]}"
                )
            if traj.act_dim != first.act_dim:
                raise ValueError(
                    f"trajectories[{i}] has acts of shape (T, {traj.act_dim}) but "
                    f"trajectories[0] has (T, {first.act_dim})"
                )
        if not isinstance(self.expert, str) or not self.expert:
            raise ValueError(f"expert must be a non-empty string, got {self.expert!r}")
        if self.seed is not None and (
            isinstance(self.seed, bool) or not isinstance(self.seed, int | np.integer)
        ):
            raise TypeError(f"seed must be an int or None, got {type(self.seed).__name__}")
        if not isinstance(self.env_spec, Mapping):
            raise TypeError(f"env_spec must be a dict, got {type(self.env_spec).__name__}")
        env_spec = _json_copy(dict(self.env_spec), "env_spec")
        for key, actual in (
            ("obs_dim", first.obs_dim),
            ("act_dim", first.act_dim),
            ("discrete", first.discrete),
        ):
            if env_spec.get(key) is not None and env_spec[key] != actual:
                raise ValueError(
                    f"env_spec[{key!r}] is {env_spec[key]!r} but the trajectories have "
                    f"{key} {actual!r}"
                )
        for name in ("dtail_version", "created"):
            if not isinstance(getattr(self, name), str):
                raise TypeError(f"{name} must be a string, got {getattr(self, name)!r}")
        try:
            _dt.datetime.fromisoformat(self.created)
        except ValueError as e:
            raise ValueError(f"created must be an ISO-8601 time, got {self.created!r}") from e
        object.__setattr__(self, "trajectories", trajs)
        object.__setattr__(self, "env_spec", env_spec)
        if self.seed is not None:
            object.__setattr__(self, "seed", int(self.seed))

    # -- sequence ------------------------------------------------------------------------

    def __len__(self) -> int:
        return len(self.trajectories)

    @overload
    def __getitem__(self, index: int) -> Trajectory: ...

    @overload
    def __getitem__(self, index: slice) -> Demonstrations: ...

    def __getitem__(self, index: int | slice) -> Trajectory | Demonstrations:
        if isinstance(index, slice):
            return self._with(self.trajectories[index])
        return self.trajectories[index]

    def __iter__(self) -> Iterator[Trajectory]:
        return iter(self.trajectories)

    def __repr__(self) -> str:
        return (
            f"Demonstrations(task={self.task!r}, domain={self.domain.name!r}, "
            f"expert={self.expert!r}, n={len(self)}, n_transitions={self.n_transitions}, "
            f"obs_dim={self.obs_dim}, act_dim={self.act_dim}, discrete={self.discrete}, "
            f"success_rate={self.success_rate:.2f})"
        )

    def _with(self, trajectories: Sequence[Trajectory]) -> Demonstrations:
        return Demonstrations(
            tuple(trajectories),
            expert=self.expert,
            seed=self.seed,
            env_spec=self.env_spec,
            dtail_version=self.dtail_version,
            created=self.created,
        )

    # -- summaries -----------------------------------------------------------------------

    @property
    def task(self) -> str:
        """The task of every trajectory."""
        return self.trajectories[0].task

    @property
    def domain(self) -> Domain:
        """The domain of every trajectory."""
        return self.trajectories[0].domain

    @property
    def obs_dim(self) -> int:
        """d_s."""
        return self.trajectories[0].obs_dim

    @property
    def act_dim(self) -> int:
        """d_a for continuous actions; 1 for discrete (the buffer's action column)."""
        return self.trajectories[0].act_dim

    @property
    def discrete(self) -> bool:
        """True when actions are integer indices."""
        return self.trajectories[0].discrete

    @property
    def n_actions(self) -> int | None:
        """Number of discrete actions: ``env_spec["n_actions"]`` if given, else the largest
        index seen + 1; None for continuous actions."""
        if not self.discrete:
            return None
        n = self.env_spec.get("n_actions")
        if n is not None:
            return int(n)
        return 1 + max(int(t.acts.max()) for t in self.trajectories)

    @property
    def n_transitions(self) -> int:
        """Total number of transitions (sum of T)."""
        return sum(len(t) for t in self.trajectories)

    @property
    def success_rate(self) -> float:
        """Fraction of successful trajectories, in [0, 1]."""
        return sum(t.success for t in self.trajectories) / len(self.trajectories)

    @property
    def returns(self) -> NDArray[np.float64]:
        """``(n,)`` undiscounted returns; raises if a trajectory has no rewards."""
        out = np.empty(len(self), dtype=np.float64)
        for i, t in enumerate(self.trajectories):
            r = t.ret
            if r is None:
                raise ValueError(f"trajectories[{i}] has no rewards (rews is None)")
            out[i] = r
        return out

    def filter_successful(self) -> Demonstrations:
        """The successful trajectories, with the same metadata; raises if there are none."""
        kept = [t for t in self.trajectories if t.success]
        if not kept:
            raise ValueError(
                f"none of the {len(self)} trajectories of task {self.task!r} is successful"
            )
        return self._with(kept)

    def check_compatible(
        self,
        *,
        task: str | None = None,
        obs_dim: int | None = None,
        act_dim: int | None = None,
        discrete: bool | None = None,
        domain: Domain | None = None,
    ) -> None:
        """Raises `ValueError` naming both sides if these demonstrations don't fit what an
        agent or env expects. Arguments left None are not checked."""
        if task is not None and task != self.task:
            raise ValueError(f"demonstrations are of task {self.task!r} but {task!r} was expected")
        if domain is not None and domain != self.domain:
            raise ValueError(
                f"demonstrations are of domain {self.domain} but {domain} was expected"
            )
        if discrete is not None and bool(discrete) != self.discrete:
            kind = "discrete" if self.discrete else "continuous"
            want = "discrete" if discrete else "continuous"
            raise ValueError(f"demonstrations have {kind} actions but {want} were expected")
        if obs_dim is not None and obs_dim != self.obs_dim:
            raise ValueError(
                f"demonstrations have obs of shape (T+1, {self.obs_dim}) but "
                f"(T+1, {obs_dim}) was expected"
            )
        if act_dim is not None and act_dim != self.act_dim:
            shape = "(T,) (act_dim 1)" if self.discrete else f"(T, {self.act_dim})"
            raise ValueError(
                f"demonstrations have acts of shape {shape} but act_dim {act_dim} was expected"
            )

    # -- buffers -------------------------------------------------------------------------

    def to_buffer(
        self,
        *,
        task_id: int = 0,
        buffer: ReplayBuffer | None = None,
        seed: int = 0,
        episode_offset: int = 0,
    ) -> ReplayBuffer:
        """All transitions in a `ReplayBuffer`, added in one call.

        Row k of trajectory i holds ``obs[k]``, ``acts[k]``, ``rews[k]`` (0 where rewards
        are missing), ``obs[k+1]``, ``done`` = 1.0 only on the last row of a *terminal*
        trajectory (a truncated one is not done: its last state may be bootstrapped),
        ``episode = episode_offset + i``, ``t = k`` and ``task = task_id``. Discrete
        actions are stored as one float column.

        Args:
            task_id: task id written to every row.
            buffer: buffer to append to (its obs_dim / act_dim must match); by default a new
                one with capacity `n_transitions`. A full buffer overwrites its oldest rows.
            seed: sampling seed of the new buffer (unused when `buffer` is given).
            episode_offset: added to the trajectory index to form the episode id.
        """
        if buffer is None:
            buffer = ReplayBuffer(self.n_transitions, self.obs_dim, self.act_dim, seed=seed)
        elif buffer.obs_dim != self.obs_dim or buffer.act_dim != self.act_dim:
            raise ValueError(
                f"buffer has obs_dim {buffer.obs_dim} and act_dim {buffer.act_dim} but the "
                f"demonstrations have obs_dim {self.obs_dim} and act_dim {self.act_dim}"
            )
        trajs = self.trajectories
        lengths = np.array([len(t) for t in trajs], dtype=np.int64)
        obs = np.concatenate([t.obs[:-1] for t in trajs])
        next_obs = np.concatenate([t.obs[1:] for t in trajs])
        acts = np.concatenate([t.acts for t in trajs]).astype(np.float32, copy=False)
        acts = acts.reshape(-1, self.act_dim)
        rews = np.concatenate(
            [t.rews if t.rews is not None else np.zeros(len(t), np.float32) for t in trajs]
        )
        done = np.zeros(obs.shape[0], dtype=np.float32)
        ends = np.cumsum(lengths) - 1
        done[ends] = np.array([t.terminal for t in trajs], dtype=np.float32)
        episode = np.repeat(np.arange(len(trajs), dtype=np.int64) + episode_offset, lengths)
        starts = np.repeat(ends - lengths + 1, lengths)
        step = np.arange(obs.shape[0], dtype=np.int64) - starts
        buffer.add(obs, acts, rews, next_obs, done, episode=episode, t=step, task=task_id)
        return buffer
