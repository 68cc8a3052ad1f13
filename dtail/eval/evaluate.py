"""Policy evaluation under the protocol of DESIGN.md §3 (docs/evaluation.md).

`evaluate` runs ``n_episodes`` episodes of one registered task with deterministic actions,
resetting episode ``i`` with `dtail.eval.seeds.eval_seed` ``(seed, i)`` (disjoint from every
training seed), and returns an `EvalResult`: success rate from ``info["is_success"]`` at the
last step of each episode, mean ± std of the true env return, episode lengths.
"""

from __future__ import annotations

import math
import numbers
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np

from dtail.eval.seeds import EVAL_SEED_OFFSET, EVAL_SEEDS_PER_RUN, eval_seed

__all__ = ["MAX_ENV_SEED", "EvalResult", "Policy", "PolicyLike", "evaluate", "max_eval_base_seed"]

#: The largest reset seed every env takes (NumPy's legacy seeding, e.g. Meta-World's).
MAX_ENV_SEED: int = 2**32 - 1


def max_eval_base_seed(n_episodes: int) -> int:
    """The largest base seed `evaluate` takes for `n_episodes` episodes: its last episode's
    seed ``eval_seed(seed, n_episodes - 1)`` must stay at most `MAX_ENV_SEED`."""
    return (MAX_ENV_SEED - EVAL_SEED_OFFSET - (n_episodes - 1)) // EVAL_SEEDS_PER_RUN


@runtime_checkable
class Policy(Protocol):
    """Anything with SB3's ``predict(obs, deterministic=...) -> (action, state)``.

    Multi-task agents additionally accept ``task=...`` (`evaluate` passes it when given).
    """

    def predict(self, observation: Any, *args: Any, **kwargs: Any) -> Any:
        """The action for one (unbatched) observation, as ``(action, state)``."""
        ...


#: What `evaluate` accepts: an SB3-style `Policy`, or a plain callable ``obs -> action``.
PolicyLike = Policy | Callable[..., Any]


@dataclass(frozen=True)
class EvalResult:
    """The outcome of `evaluate`: per-episode records and their summary.

    Attributes:
        env_name: the registered task that was evaluated.
        n_episodes: number of episodes.
        success_rate: fraction of successful episodes, in [0, 1].
        mean_return: mean of the true (undiscounted) env return over the episodes.
        std_return: population standard deviation (ddof = 0) of the returns.
        returns: per-episode returns.
        successes: per-episode success (``info["is_success"]`` at the episode's last step).
        lengths: per-episode number of steps.
        seeds: per-episode reset seeds (``eval_seed(seed, i)``).
        wall_time_s: wall-clock seconds the evaluation took.
        seed: the base seed the episode seeds were derived from (``None`` if unknown).
        physics: the physics overrides the env ran with (the entry's own and the caller's).
        deterministic: whether actions were deterministic.
    """

    env_name: str
    n_episodes: int
    success_rate: float
    mean_return: float
    std_return: float
    returns: tuple[float, ...]
    successes: tuple[bool, ...]
    lengths: tuple[int, ...]
    seeds: tuple[int, ...]
    wall_time_s: float
    seed: int | None = None
    physics: dict[str, Any] = field(default_factory=dict, hash=False, compare=True)
    deterministic: bool = True
    observations: tuple[np.ndarray, ...] = field(default=(), hash=False, compare=False, repr=False)
    """Per episode, the states it visited (reset state first, final state last) when
    `evaluate` was asked to keep them (``keep_observations=True``); else empty. Not part of
    `to_dict`."""

    def __post_init__(self) -> None:
        for name, cast in (
            ("returns", float),
            ("successes", bool),
            ("lengths", int),
            ("seeds", int),
        ):
            values = getattr(self, name)
            if isinstance(values, str | bytes) or not isinstance(values, Sequence | np.ndarray):
                raise TypeError(f"EvalResult.{name} must be a sequence, got {values!r}")
            object.__setattr__(self, name, tuple(cast(v) for v in values))
            if len(getattr(self, name)) != self.n_episodes:
                raise ValueError(
                    f"EvalResult.{name} has {len(getattr(self, name))} entries, expected "
                    f"n_episodes={self.n_episodes}"
                )
        if not 0.0 <= self.success_rate <= 1.0:
            raise ValueError(f"EvalResult.success_rate must be in [0, 1], got {self.success_rate}")
        object.__setattr__(self, "physics", dict(self.physics or {}))

    @property
    def success_pct(self) -> float:
        """The success rate in percent (0..100)."""
        return 100.0 * self.success_rate

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able dict (tuples become lists); inverse of `from_dict`."""
        return {
            "env_name": self.env_name,
            "n_episodes": self.n_episodes,
            "success_rate": self.success_rate,
            "mean_return": self.mean_return,
            "std_return": self.std_return,
            "returns": list(self.returns),
            "successes": list(self.successes),
            "lengths": list(self.lengths),
            "seeds": list(self.seeds),
            "wall_time_s": self.wall_time_s,
            "seed": self.seed,
            "physics": _jsonable_physics(self.physics),
            "deterministic": self.deterministic,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> EvalResult:
        """Rebuild an `EvalResult` from `to_dict` output (unknown keys are ignored).

        Raises:
            ValueError: a required key is missing.
        """
        required = (
            "env_name",
            "n_episodes",
            "success_rate",
            "mean_return",
            "std_return",
            "returns",
            "successes",
            "lengths",
            "seeds",
            "wall_time_s",
        )
        missing = [k for k in required if k not in data]
        if missing:
            raise ValueError(f"EvalResult dict is missing {missing}; got keys {sorted(data)}")
        return cls(
            env_name=str(data["env_name"]),
            n_episodes=int(data["n_episodes"]),
            success_rate=float(data["success_rate"]),
            mean_return=float(data["mean_return"]),
            std_return=float(data["std_return"]),
            returns=data["returns"],
            successes=data["successes"],
            lengths=data["lengths"],
            seeds=data["seeds"],
            wall_time_s=float(data["wall_time_s"]),
            seed=None if data.get("seed") is None else int(data["seed"]),
            physics=dict(data.get("physics") or {}),
            deterministic=bool(data.get("deterministic", True)),
        )

    def __str__(self) -> str:
        return (
            f"{self.env_name}: {self.success_pct:.1f}% success, return "
            f"{self.mean_return:.1f} ± {self.std_return:.1f} ({self.n_episodes} episodes)"
        )


def _jsonable_physics(physics: Mapping[str, Any]) -> dict[str, Any]:
    def convert(value: Any) -> Any:
        if isinstance(value, Mapping):
            return {str(k): convert(v) for k, v in value.items()}
        if isinstance(value, np.ndarray):
            return value.tolist()
        if isinstance(value, tuple | list):
            return [convert(v) for v in value]
        if isinstance(value, np.generic):
            return value.item()
        return value

    return convert(physics)


def _predict(policy: PolicyLike, obs: Any, task: Any, deterministic: bool) -> Any:
    """One action from ``policy`` (SB3-style ``predict`` or a plain callable)."""
    kwargs: dict[str, Any] = {} if task is None else {"task": task}
    predict = getattr(policy, "predict", None)
    if callable(predict):
        out = predict(obs, deterministic=deterministic, **kwargs)
        return out[0] if isinstance(out, tuple) else out
    if callable(policy):
        return policy(obs, **kwargs)
    raise TypeError(
        f"policy must have predict(obs, deterministic=...) or be a callable obs -> action, "
        f"got {type(policy).__name__}"
    )


def _env_action(action: Any, space: gym.Space[Any], env_name: str) -> Any:
    """``action`` in the form ``space`` expects (int for Discrete, shaped array for Box)."""
    if isinstance(space, gym.spaces.Discrete):
        arr = np.asarray(action)
        if arr.size != 1:
            raise ValueError(
                f"policy returned an action of shape {arr.shape} for {env_name!r}, whose "
                f"action space {space} takes one integer"
            )
        return int(arr.reshape(()))
    if isinstance(space, gym.spaces.Box):
        arr = np.asarray(action, dtype=space.dtype)
        if arr.size != math.prod(space.shape):
            raise ValueError(
                f"policy returned an action of shape {arr.shape} for {env_name!r}, whose "
                f"action space {space} has shape {space.shape}"
            )
        return arr.reshape(space.shape)
    return action


def evaluate(
    policy: PolicyLike,
    env_name: str,
    *,
    n_episodes: int = 100,
    seed: int,
    physics: Mapping[str, Any] | None = None,
    task: Any = None,
    deterministic: bool = True,
    progress: bool = False,
    keep_observations: bool = False,
) -> EvalResult:
    """Evaluate ``policy`` on ``n_episodes`` episodes of task ``env_name`` (DESIGN §3).

    One env, ``make_env(env_name, seed=eval_seed(seed, 0), physics=physics)``, is built and
    episode ``i`` starts with ``reset(seed=eval_seed(seed, i))``. An episode's success is
    ``info["is_success"]`` at its last step (the task's success rule, `dtail.envs`); its return
    is the sum of the true env rewards.

    Args:
        policy: an object with SB3's ``predict(obs, deterministic=...) -> (action, state)``,
            or a plain callable ``obs -> action``. Observations are passed unbatched.
        env_name: a registered task name (`dtail.envs.task_names`).
        n_episodes: number of episodes (≥ 1; at most 10,000 per base seed).
        seed: the base seed of the evaluation seeds (≥ 0).
        physics: physics overrides for MuJoCo tasks, as in `dtail.envs.make_env`.
        task: when not ``None``, passed as ``predict(obs, task=task, ...)`` (or
            ``policy(obs, task=task)``) — for multi-task agents.
        deterministic: passed to ``predict``.
        progress: show a tqdm progress bar over episodes.
        keep_observations: keep every episode's visited states in
            `EvalResult.observations` (what `selection: demo_states` compares with the
            demonstrations).

    Returns:
        The `EvalResult`.

    Raises:
        ValueError: ``n_episodes <= 0`` or above 10,000, bad ``seed`` (negative, or episode
            seeds past 2**32 - 1: see `max_eval_base_seed`) — all before any env is built —,
            unknown task, an action of the wrong shape.
        RuntimeError: the env did not report ``info["is_success"]`` at an episode's end.
    """
    if isinstance(n_episodes, bool) or not isinstance(n_episodes, numbers.Integral):
        raise TypeError(f"n_episodes must be an int, got {n_episodes!r}")
    if n_episodes <= 0:
        raise ValueError(f"n_episodes must be >= 1, got n_episodes={n_episodes}")
    seeds = [eval_seed(seed, i) for i in range(int(n_episodes))]  # validates seed and n
    if seeds[-1] > MAX_ENV_SEED:
        raise ValueError(
            f"seed={seed} with n_episodes={n_episodes} derives evaluation episode seeds up to "
            f"{seeds[-1]} (1_000_000 + 10_000 * seed + i), above 2**32 - 1, the largest seed "
            f"an env accepts; use seed <= {max_eval_base_seed(int(n_episodes))}"
        )

    from dtail.envs import get_task, make_env

    horizon = get_task(env_name).horizon
    start = time.perf_counter()
    env = make_env(env_name, seed=seeds[0], physics=physics)
    returns: list[float] = []
    successes: list[bool] = []
    lengths: list[int] = []
    visited: list[np.ndarray] = []
    episodes: Any = range(len(seeds))
    if progress:
        from tqdm.auto import tqdm

        episodes = tqdm(episodes, desc=f"evaluate {env_name}", unit="episode")
    try:
        applied_physics = env.get_wrapper_attr("physics")
        for i in episodes:
            obs, _ = env.reset(seed=seeds[i])
            total, steps, done, info = 0.0, 0, False, {}
            states = [np.array(obs, copy=True)] if keep_observations else None
            while not done:
                action = _env_action(
                    _predict(policy, obs, task, deterministic), env.action_space, env_name
                )
                obs, reward, terminated, truncated, info = env.step(action)
                if states is not None:
                    states.append(np.array(obs, copy=True))
                total += float(reward)
                steps += 1
                done = bool(terminated or truncated)
                if not done and steps > horizon:
                    raise RuntimeError(
                        f"{env_name!r} ran {steps} steps without ending; its horizon is {horizon}"
                    )
            if "is_success" not in info:
                raise RuntimeError(
                    f"{env_name!r} did not report info['is_success'] at the end of episode {i} "
                    f"(seed {seeds[i]}); is it a dtail.envs.make_env env?"
                )
            returns.append(total)
            if states is not None:
                visited.append(np.stack(states))
            successes.append(bool(info["is_success"]))
            lengths.append(steps)
    finally:
        env.close()
    wall = time.perf_counter() - start
    rets = np.asarray(returns, dtype=np.float64)
    return EvalResult(
        env_name=env_name,
        n_episodes=len(seeds),
        success_rate=float(np.mean(successes)),
        mean_return=float(rets.mean()),
        std_return=float(rets.std()),
        returns=tuple(returns),
        successes=tuple(successes),
        lengths=tuple(lengths),
        seeds=tuple(seeds),
        wall_time_s=wall,
        seed=int(seed),
        physics=_jsonable_physics(applied_physics or {}),
        deterministic=bool(deterministic),
        observations=tuple(visited),
    )
