"""The envs a rollout steps: in this process, or spread over worker processes.

Meta-World's and Adroit's steps are mostly Python (observations, rewards), so on a machine
with free cores the rollout's env time shrinks with the number of workers
(`AdversarialConfig.env_workers`; docs/benchmarks.md). Both pools step the same envs, built
by the same factory, with the same seeds and actions, so they return the same rollouts
bit for bit: the workers change the speed, never the numbers.

A pool steps every env once per call and resets an env whose episode ended (unseeded, as
``env.reset()``), returning the reset observation in its place, the episode's last
observation where it was truncated, and the final step's ``info["is_success"]``. `run`
hands each process its own chunk of envs and a function to run on them: a whole rollout
(`dtail.agents.core.rollout`), so that the processes step their envs for a rollout's every
step without waiting for each other.
"""

from __future__ import annotations

import contextlib
import itertools
import multiprocessing as mp
import pickle
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from multiprocessing.connection import Connection
from typing import Any

import gymnasium as gym
import numpy as np

__all__ = [
    "EnvPool",
    "PoolStep",
    "ProcessEnvPool",
    "SerialEnvPool",
    "make_env_pool",
    "reset_envs",
    "step_envs",
]

EnvFactory = Callable[[], gym.Env[Any, Any]]


@dataclass
class PoolStep:
    """One step of every env of a pool; arrays have one row per env."""

    obs: np.ndarray
    """The next observations: the reset observation where the episode ended."""
    rewards: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    successes: np.ndarray
    """``info["is_success"]`` of the final step where the episode ended (else False)."""
    final_obs: dict[int, np.ndarray]
    """Env index → the last observation of an episode truncated (not terminated) here."""


# one env step's outcome: (obs, reward, terminated, truncated, success, final obs or None)
_Outcome = tuple[np.ndarray, float, bool, bool, bool, np.ndarray | None]


def _step_envs(envs: Sequence[gym.Env[Any, Any]], actions: Sequence[Any]) -> list[_Outcome]:
    """Steps each env with its action, resetting those whose episode ended."""
    out: list[_Outcome] = []
    for env, a in zip(envs, actions, strict=True):
        o, r, terminated, truncated, info = env.step(a)
        success, final = False, None
        if terminated or truncated:
            success = bool(info.get("is_success", False))
            if truncated and not terminated:
                final = np.asarray(o)
            o, _ = env.reset()
        out.append((np.asarray(o), float(r), bool(terminated), bool(truncated), success, final))
    return out


def step_envs(envs: Sequence[gym.Env[Any, Any]], actions: Sequence[Any]) -> PoolStep:
    """One step of each of `envs` with its action, as `EnvPool.step` (for `EnvPool.run`)."""
    return _gather(_step_envs(envs, actions))


def reset_envs(envs: Sequence[gym.Env[Any, Any]], seeds: Sequence[int]) -> np.ndarray:
    """Resets env i of `envs` with ``seeds[i]``, as `EnvPool.reset` (for `EnvPool.run`)."""
    return np.stack(
        [np.asarray(env.reset(seed=int(s))[0]) for env, s in zip(envs, seeds, strict=True)]
    )


ChunkFn = Callable[..., Any]
"""What `EnvPool.run` runs: ``fn(envs, *args)`` on one process's chunk of envs; a
module-level function (it is sent to the workers by name)."""


def _gather(outcomes: list[_Outcome]) -> PoolStep:
    return PoolStep(
        obs=np.stack([o[0] for o in outcomes]),
        rewards=np.array([o[1] for o in outcomes], dtype=np.float64),
        terminated=np.array([o[2] for o in outcomes], dtype=bool),
        truncated=np.array([o[3] for o in outcomes], dtype=bool),
        successes=np.array([o[4] for o in outcomes], dtype=bool),
        final_obs={e: o[5] for e, o in enumerate(outcomes) if o[5] is not None},
    )


class EnvPool:
    """`n` envs of one task, stepped together (`SerialEnvPool`, `ProcessEnvPool`), in
    contiguous chunks, one per process (`bounds`)."""

    n: int
    bounds: list[tuple[int, int]]
    """The (start, stop) env indices of each process's chunk, this process's first."""

    def run(self, fn: ChunkFn, args: Sequence[tuple[Any, ...]]) -> list[Any]:
        """``fn(chunk's envs, *args[i])`` on chunk i (`bounds`), all chunks at once; the
        results in chunk order. A worker's exception is raised here with its traceback."""
        if len(args) != len(self.bounds):
            raise ValueError(
                f"expected {len(self.bounds)} argument tuples (one per chunk), got {len(args)}"
            )
        return self._run(fn, args)

    def _run(self, fn: ChunkFn, args: Sequence[tuple[Any, ...]]) -> list[Any]:
        raise NotImplementedError

    def _split(self, values: Sequence[Any]) -> list[tuple[Any, ...]]:
        if len(values) != self.n:
            raise ValueError(f"expected {self.n} values (one per env), got {len(values)}")
        return [(list(values[a:b]),) for a, b in self.bounds]

    def reset(self, seeds: Sequence[int]) -> np.ndarray:
        """Resets env i with ``seeds[i]``; the observations, one row per env."""
        return np.concatenate(self.run(reset_envs, self._split([int(s) for s in seeds])))

    def step(self, actions: Sequence[Any]) -> PoolStep:
        """Steps env i with ``actions[i]`` (what the env receives)."""
        parts: list[PoolStep] = self.run(step_envs, self._split(actions))
        return PoolStep(
            obs=np.concatenate([p.obs for p in parts]),
            rewards=np.concatenate([p.rewards for p in parts]),
            terminated=np.concatenate([p.terminated for p in parts]),
            truncated=np.concatenate([p.truncated for p in parts]),
            successes=np.concatenate([p.successes for p in parts]),
            final_obs={
                a + e: o
                for p, (a, _) in zip(parts, self.bounds, strict=True)
                for e, o in p.final_obs.items()
            },
        )

    def close(self) -> None:
        raise NotImplementedError


class SerialEnvPool(EnvPool):
    """The envs in this process, stepped one after the other."""

    def __init__(self, envs: Sequence[gym.Env[Any, Any]]) -> None:
        self.envs = list(envs)
        self.n = len(self.envs)
        self.bounds = [(0, self.n)]

    def _run(self, fn: ChunkFn, args: Sequence[tuple[Any, ...]]) -> list[Any]:
        return [fn(self.envs, *args[0])]

    def close(self) -> None:
        for env in self.envs:
            env.close()


_SPIN_S = 0.003
"""How long a waiting side polls its pipe before it blocks: a rollout's next step comes
within a few milliseconds, and a process that slept is woken late and steps its envs
slower (measured in docs/benchmarks.md); the PPO update between rollouts is long enough
for the workers to block."""


def _recv(conn: Connection) -> Any:
    """`conn.recv()`, polling for up to `_SPIN_S` first."""
    end = time.perf_counter() + _SPIN_S
    while not conn.poll() and time.perf_counter() < end:
        pass
    return conn.recv()


def _worker(conn: Connection, factory: EnvFactory, n: int) -> None:
    """A worker's loop: builds its n envs, then answers reset / step / close."""
    envs: list[gym.Env[Any, Any]] = []
    try:
        envs = [factory() for _ in range(n)]
        conn.send(("ok", None))
        while True:
            cmd, payload = _recv(conn)
            if cmd != "run":  # "close"
                break
            fn, args = payload
            conn.send(("ok", fn(envs, *args)))
    except (EOFError, KeyboardInterrupt):
        pass
    except Exception:  # reported to the parent, which raises with the traceback
        conn.send(("error", traceback.format_exc()))
    finally:
        for env in envs:
            env.close()
        conn.close()


class ProcessEnvPool(EnvPool):
    """`n` envs in `workers` + 1 contiguous chunks (the first ones one env larger): this
    process steps the first chunk while `workers` worker processes step the others.

    The processes start with ``forkserver`` (``spawn`` where it is missing), as SB3's
    `SubprocVecEnv` does, so `factory` must be picklable and a script that starts them
    needs the ``if __name__ == "__main__":`` guard.
    """

    def __init__(self, factory: EnvFactory, n: int, *, workers: int, name: str = "env") -> None:
        if not 1 <= workers < n:
            raise ValueError(f"env_workers must lie in [1, n_envs={n}), got {workers}")
        try:
            pickle.dumps(factory)
        except Exception as e:
            raise ValueError(
                f"env_workers > 0 needs a task that can be sent to a worker process; "
                f"{name!r} cannot be pickled ({e}). Use a registered dtail env name, or "
                "env_workers=0."
            ) from e
        self.n, self.name = n, name
        k = workers + 1
        sizes = [n // k + (1 if i < n % k else 0) for i in range(k)]
        ends = np.cumsum([0, *sizes]).tolist()
        self.bounds = list(itertools.pairwise(ends))
        methods = mp.get_all_start_methods()
        ctx: Any = mp.get_context("forkserver" if "forkserver" in methods else "spawn")
        self._local = [factory() for _ in range(sizes[0])]
        self._conns: list[Connection] = []
        self._procs: list[Any] = []
        for size in sizes[1:]:
            parent, child = ctx.Pipe()
            proc = ctx.Process(target=_worker, args=(child, factory, size), daemon=True)
            proc.start()
            child.close()
            self._conns.append(parent)
            self._procs.append(proc)
        self._receive()  # every worker has built its envs

    def _receive(self) -> list[Any]:
        results, errors = [], []
        for i, conn in enumerate(self._conns):
            try:
                status, payload = _recv(conn)
            except EOFError:
                status, payload = "error", "the worker process died"
            if status == "error":
                errors.append(f"worker {i + 1}: {payload}")
            results.append(payload)
        if errors:
            self.close()
            raise RuntimeError(f"an env worker of {self.name!r} failed:\n" + "\n".join(errors))
        return results

    def _run(self, fn: ChunkFn, args: Sequence[tuple[Any, ...]]) -> list[Any]:
        for conn, a in zip(self._conns, args[1:], strict=True):
            conn.send(("run", (fn, a)))
        try:
            own = fn(self._local, *args[0])
        finally:  # the workers' answers are read even if this chunk failed
            others = self._receive()
        return [own, *others]

    def close(self) -> None:
        for conn in self._conns:
            with contextlib.suppress(BrokenPipeError, OSError):
                conn.send(("close", None))
        for proc in self._procs:
            proc.join(timeout=5)
            if proc.is_alive():
                proc.terminate()
        for conn in self._conns:
            conn.close()
        for env in self._local:
            env.close()
        self._conns, self._procs, self._local = [], [], []


def make_env_pool(factory: EnvFactory, n: int, *, workers: int, name: str = "env") -> EnvPool:
    """`n` envs from `factory`: all in this process (`workers` 0), or shared between this
    process and `workers` worker processes."""
    if workers == 0:
        return SerialEnvPool([factory() for _ in range(n)])
    return ProcessEnvPool(factory, n, workers=workers, name=name)
