"""Replay buffer of transitions over the Rust core (`dtail._rust.ReplayBuffer`)."""

from __future__ import annotations

import os
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from dtail import _rust
from dtail._arrays import as_column, as_i64, as_rows, check_int, check_seed

__all__ = ["ReplayBuffer", "ReplaySample"]


class ReplaySample(NamedTuple):
    """A batch of `n` transitions."""

    obs: NDArray[np.float32]
    """(n, obs_dim) states."""
    act: NDArray[np.float32]
    """(n, act_dim) actions."""
    rew: NDArray[np.float32]
    """(n,) rewards."""
    next_obs: NDArray[np.float32]
    """(n, obs_dim) next states."""
    done: NDArray[np.float32]
    """(n,) 1.0 where the episode ended at this transition."""
    episode: NDArray[np.int64]
    """(n,) episode ids."""
    t: NDArray[np.int64]
    """(n,) step index inside the episode."""
    task: NDArray[np.int64]
    """(n,) task ids."""


class ReplayBuffer:
    """Fixed-capacity ring buffer of transitions with per-row `episode`, `t` and `task`.

    Storage lives in Rust and is never reallocated; `obs`, `act`, `rew`, `next_obs`,
    `done`, `episode`, `t` and `task` are read-only zero-copy views of the stored rows in
    storage order (when full, new rows overwrite the oldest in place, and earlier views show
    them). Sampling is uniform with replacement from a seeded generator: the same seed and
    the same adds give the same samples.

    Args:
        capacity: maximum number of rows.
        obs_dim: state size.
        act_dim: action size (1 for a discrete action index).
        seed: seed of the sampling generator.
    """

    def __init__(self, capacity: int, obs_dim: int, act_dim: int, *, seed: int) -> None:
        capacity = check_int(capacity, "capacity")
        obs_dim = check_int(obs_dim, "obs_dim")
        act_dim = check_int(act_dim, "act_dim")
        self._core = _rust.ReplayBuffer(capacity, obs_dim, act_dim, check_seed(seed))

    @classmethod
    def _wrap(cls, core: _rust.ReplayBuffer) -> ReplayBuffer:
        buf = cls.__new__(cls)
        buf._core = core
        return buf

    @property
    def capacity(self) -> int:
        """Maximum number of rows."""
        return self._core.capacity

    @property
    def obs_dim(self) -> int:
        """State size."""
        return self._core.obs_dim

    @property
    def act_dim(self) -> int:
        """Action size."""
        return self._core.act_dim

    @property
    def pos(self) -> int:
        """Storage row the next transition is written to."""
        return self._core.pos

    def __len__(self) -> int:
        return len(self._core)

    def __repr__(self) -> str:
        return (
            f"ReplayBuffer(len={len(self)}, capacity={self.capacity}, "
            f"obs_dim={self.obs_dim}, act_dim={self.act_dim})"
        )

    def tasks(self) -> list[int]:
        """The task ids present, sorted."""
        return self._core.tasks()

    def add(
        self,
        obs: Any,
        act: Any,
        rew: Any,
        next_obs: Any,
        done: Any,
        *,
        episode: Any,
        t: Any,
        task: Any = 0,
    ) -> None:
        """Appends `n` transitions (leading dimension n; a single 1-D row is n = 1).

        `rew`, `done`, `episode`, `t` and `task` are `(n,)` arrays or scalars broadcast to
        every row. `episode`, `t` and `task` must fit int64: a value outside (e.g.
        `np.uint64(2**64 - 1)`) is a `ValueError` naming the field, and nothing is stored.
        """
        try:  # fast path: inputs already float32 / int64 (or plain numbers)
            self._core.add(obs, act, rew, next_obs, done, episode, t, task)
            return
        except (TypeError, ValueError):
            pass  # convert below; a second failure is the user's error and propagates
        obs = as_rows(obs, "obs", self._core.obs_dim)
        n = obs.shape[0]
        act = as_rows(act, "act", self._core.act_dim)
        next_obs = as_rows(next_obs, "next_obs", self._core.obs_dim)
        for name, arr in (("act", act), ("next_obs", next_obs)):
            if arr.shape[0] != n:
                raise ValueError(f"{name} has {arr.shape[0]} rows but obs has {n}")
        self._core.add(
            obs,
            act,
            as_column(rew, "rew", n),
            next_obs,
            as_column(done, "done", n),
            as_column(episode, "episode", n, convert=as_i64),
            as_column(t, "t", n, convert=as_i64),
            as_column(task, "task", n, convert=as_i64),
        )

    def sample(self, batch_size: int, *, task: int | None = None) -> ReplaySample:
        """`batch_size` rows drawn uniformly with replacement (only rows of `task` if given).

        A `batch_size` whose sample would allocate more than `dtail._rust.MAX_ALLOC_BYTES`
        (16 GiB), and a `task` outside int64, are a `ValueError` naming them.
        """
        return ReplaySample(*self._core.sample(batch_size, task))

    def sample_aligned(self, batch_size: int, t: int, *, task: int | None = None) -> ReplaySample:
        """`batch_size` rows whose step index is `t`, or the nearest stored step index
        (ties go to the smaller one) when no row has `t`. Sizes and ids are checked as in
        `sample` (`t` must fit int64)."""
        return ReplaySample(*self._core.sample_aligned(batch_size, t, task))

    @property
    def obs(self) -> NDArray[np.float32]:
        """Read-only view (len, obs_dim) of the stored states."""
        return self._core.view("obs")

    @property
    def act(self) -> NDArray[np.float32]:
        """Read-only view (len, act_dim) of the stored actions."""
        return self._core.view("act")

    @property
    def rew(self) -> NDArray[np.float32]:
        """Read-only view (len,) of the stored rewards."""
        return self._core.view("rew")

    @property
    def next_obs(self) -> NDArray[np.float32]:
        """Read-only view (len, obs_dim) of the stored next states."""
        return self._core.view("next_obs")

    @property
    def done(self) -> NDArray[np.float32]:
        """Read-only view (len,) of the stored done flags."""
        return self._core.view("done")

    @property
    def episode(self) -> NDArray[np.int64]:
        """Read-only view (len,) of the stored episode ids."""
        return self._core.view("episode")

    @property
    def t(self) -> NDArray[np.int64]:
        """Read-only view (len,) of the stored step indices."""
        return self._core.view("t")

    @property
    def task(self) -> NDArray[np.int64]:
        """Read-only view (len,) of the stored task ids."""
        return self._core.view("task")

    def save(self, path: str | os.PathLike[str]) -> None:
        """Writes the buffer (rows, write position, generator state) to `path` atomically,
        with a checksum."""
        self._core.save(os.fspath(path))

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> ReplayBuffer:
        """Reads a buffer written by `save`; a missing, truncated or foreign file raises."""
        return cls._wrap(_rust.ReplayBuffer.load(os.fspath(path)))

    def get_rng_state(self) -> list[int]:
        """The sampling generator's state (four unsigned 64-bit ints)."""
        return list(self._core.rng_state)

    def set_rng_state(self, state: list[int]) -> None:
        """Restores the sampling generator's state."""
        self._core.rng_state = [int(s) for s in state]
