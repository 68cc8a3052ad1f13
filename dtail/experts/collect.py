"""Demonstration collection and expert evaluation.

`collect_demos` runs an expert in ``make_env(name, seed=seed, physics=physics)`` and records
each episode as a `dtail.data.Trajectory`. Episode i (attempt i, counting failed ones) starts
from ``env.reset(seed=seed + i)``, so the same expert, name and seed give the same episodes.

An expert is anything with SB3's ``predict(obs, deterministic=...) -> (action, state)``:
an SB3 model (a ``VecNormalize``'d one gets normalized observations; the trajectories keep
the raw ones), a `dtail.experts.ScriptedExpert`, a `dtail.experts.MPPIExpert`, or your own
object. Experts that plan with the simulator define ``attach(env)``, called after every
reset with the env that is about to be stepped.
"""

from __future__ import annotations

import math
import numbers
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from dtail.data import Demonstrations, Domain, Trajectory

__all__ = [
    "CollectStats",
    "EnvAttached",
    "Expert",
    "collect_demos",
    "evaluate_expert",
    "expert_kind",
]


@runtime_checkable
class Expert(Protocol):
    """What `collect_demos` needs of an expert: SB3's ``predict``."""

    def predict(self, observation: Any, *args: Any, **kwargs: Any) -> tuple[Any, Any]: ...


@runtime_checkable
class EnvAttached(Protocol):
    """An expert that reads the simulator: ``attach(env)`` is called after every reset."""

    def attach(self, env: Any) -> None: ...


@dataclass
class CollectStats:
    """How a collection went (returned by `collect_with_stats`).

    Attributes:
        attempts: episodes run, successful or not.
        successes: successful episodes among them.
        kept: episodes in the returned demonstrations.
        seconds: wall time of the whole collection.
        episode_seconds: wall time of each episode run.
        returns: true env return of each episode run (kept or not).
        successes_per_attempt: success flag of each episode run.
    """

    attempts: int = 0
    successes: int = 0
    kept: int = 0
    seconds: float = 0.0
    episode_seconds: list[float] = field(default_factory=list)
    returns: list[float] = field(default_factory=list)
    successes_per_attempt: list[bool] = field(default_factory=list)


def expert_kind(expert: Any) -> str:
    """The expert's kind as recorded in `Demonstrations.expert`.

    SB3 models trained by dtail: their algo (``"ppo"``…); other SB3 models: the class name
    in lower case; objects with a ``kind`` attribute (``"scripted"``, ``"mpc"``): that;
    anything else: its class name.
    """
    kind = getattr(expert, "dtail_algo", None) or getattr(expert, "kind", None)
    if isinstance(kind, str) and kind:
        return kind
    try:
        from stable_baselines3.common.base_class import BaseAlgorithm

        if isinstance(expert, BaseAlgorithm):
            return type(expert).__name__.lower()
    except ImportError:  # pragma: no cover - SB3 is a dependency
        pass
    return type(expert).__name__


def _observation_transform(expert: Any) -> Callable[[NDArray[Any]], NDArray[Any]]:
    get_vn = getattr(expert, "get_vec_normalize_env", None)
    vec_normalize = get_vn() if callable(get_vn) else None
    if vec_normalize is None:
        return lambda obs: obs
    return lambda obs: vec_normalize.normalize_obs(obs)


def _scalar_info(value: Any) -> bool | int | float | None:
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        f = float(value)
        return f if math.isfinite(f) else None
    if isinstance(value, np.ndarray) and value.shape == () and value.dtype.kind in "biuf":
        return _scalar_info(value.item())
    return None


def _keep_info(info: Mapping[str, Any]) -> dict[str, Any]:
    """The finite scalar entries of an info dict (success flags and the like)."""
    kept: dict[str, Any] = {}
    for key, value in info.items():
        scalar = _scalar_info(value)
        if scalar is not None and isinstance(key, str):
            kept[key] = scalar
    return kept


def _domain(name: str, entry: Any, physics: Mapping[str, Any] | None, applied: Any) -> Domain:
    if not applied:
        return Domain()
    label = name  # a named variant
    if physics:  # the caller's overrides, alone or on top of a variant's
        label = f"{name}+custom" if entry.variant_of else "custom"
    return Domain(label, applied)


def _space_spec(name: str, env: Any, horizon: int) -> dict[str, Any]:
    import gymnasium as gym

    obs_space, act_space = env.observation_space, env.action_space
    spec: dict[str, Any] = {"env_id": name, "horizon": int(horizon)}
    spec["obs_dim"] = int(np.prod(obs_space.shape))
    if isinstance(act_space, gym.spaces.Discrete):
        spec.update(discrete=True, act_dim=1, n_actions=int(act_space.n))
        spec.update(act_low=None, act_high=None)
    elif isinstance(act_space, gym.spaces.Box):
        spec.update(discrete=False, act_dim=int(np.prod(act_space.shape)), n_actions=None)
        spec["act_low"] = [float(x) for x in np.asarray(act_space.low).ravel()]
        spec["act_high"] = [float(x) for x in np.asarray(act_space.high).ravel()]
    else:
        raise ValueError(f"{name!r}: unsupported action space {act_space}")
    return spec


def _check_int(value: Any, what: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{what} must be an int, got {value!r}")
    if value < minimum:
        raise ValueError(f"{what} must be >= {minimum}, got {value!r}")
    return int(value)


def collect_with_stats(
    expert: Any,
    name: str,
    *,
    n: int,
    seed: int,
    physics: Mapping[str, Any] | None = None,
    only_successful: bool = True,
    max_attempts: int | None = None,
    deterministic: bool = True,
    progress: bool = True,
) -> tuple[Demonstrations, CollectStats]:
    """`collect_demos` that also returns the `CollectStats` of the run."""
    n = _check_int(n, "n", 1)
    seed = _check_int(seed, "seed", 0)
    if only_successful:
        max_attempts = (
            5 * n if max_attempts is None else _check_int(max_attempts, "max_attempts", n)
        )
    else:
        max_attempts = n
    if not hasattr(expert, "predict") or not callable(expert.predict):
        raise TypeError(
            f"expert must have a predict(obs, deterministic=...) method, got {type(expert)!r}"
        )
    import gymnasium as gym

    from dtail.envs import get_task, make_env

    entry = get_task(name)
    env = make_env(name, seed=seed, physics=physics)
    stats = CollectStats()
    kind = expert_kind(expert)
    try:
        discrete = isinstance(env.action_space, gym.spaces.Discrete)
        env_spec = _space_spec(name, env, entry.horizon)
        domain = _domain(name, entry, physics, env.get_wrapper_attr("physics"))
        task = entry.variant_of or entry.name
        transform = _observation_transform(expert)
        attach = expert.attach if isinstance(expert, EnvAttached) else None
        kept: list[Trajectory] = []
        bar = None
        if progress:
            from tqdm.auto import tqdm

            bar = tqdm(total=n, desc=f"collect {name} ({kind})", unit="demo", leave=False)
        start = time.perf_counter()
        try:
            for attempt in range(max_attempts):
                t0 = time.perf_counter()
                traj = _run_episode(
                    env,
                    expert,
                    attach,
                    transform,
                    seed=seed + attempt,
                    discrete=discrete,
                    deterministic=deterministic,
                    task=task,
                    domain=domain,
                )
                stats.attempts += 1
                stats.episode_seconds.append(time.perf_counter() - t0)
                stats.returns.append(traj.ret or 0.0)
                stats.successes_per_attempt.append(traj.success)
                stats.successes += int(traj.success)
                if traj.success or not only_successful:
                    kept.append(traj)
                    if bar is not None:
                        bar.update(1)
                if bar is not None:
                    bar.set_postfix(attempts=stats.attempts, successes=stats.successes)
                if len(kept) >= n:
                    break
                if only_successful and len(kept) + (max_attempts - stats.attempts) < n:
                    break
        finally:
            if bar is not None:
                bar.close()
        stats.seconds = time.perf_counter() - start
        stats.kept = len(kept)
    finally:
        env.close()
    if len(kept) < n:
        left = max_attempts - stats.attempts
        early = f" (stopped early: {left} attempts left could not make up the rest)" if left else ""
        raise RuntimeError(
            f"collect_demos({name!r}, expert {kind!r}, seed={seed}): only {len(kept)} of "
            f"{stats.attempts} attempted episodes succeeded; needed n={n} successful "
            f"episodes within max_attempts={max_attempts}{early}; success rule of "
            f"{name!r}: {entry.success.description}"
        )
    demos = Demonstrations(tuple(kept), expert=kind, seed=seed, env_spec=env_spec)
    return demos, stats


def _run_episode(
    env: Any,
    expert: Any,
    attach: Callable[[Any], None] | None,
    transform: Callable[[NDArray[Any]], NDArray[Any]],
    *,
    seed: int,
    discrete: bool,
    deterministic: bool,
    task: str,
    domain: Domain,
) -> Trajectory:
    obs, _ = env.reset(seed=seed)
    if attach is not None:
        attach(env)
    observations = [np.asarray(obs)]
    actions: list[Any] = []
    rewards: list[float] = []
    infos: list[dict[str, Any]] = []
    terminated = truncated = False
    info: dict[str, Any] = {}
    state = None
    episode_start = np.ones((1,), dtype=bool)
    while not (terminated or truncated):
        action, state = expert.predict(
            transform(np.asarray(obs)),
            state=state,
            episode_start=episode_start,
            deterministic=deterministic,
        )
        episode_start = np.zeros((1,), dtype=bool)
        action = np.asarray(action)
        if discrete:
            step_action: Any = int(action.reshape(-1)[0])
            actions.append(step_action)
        else:
            step_action = action.reshape(env.action_space.shape).astype(env.action_space.dtype)
            actions.append(step_action)
        obs, reward, terminated, truncated, info = env.step(step_action)
        observations.append(np.asarray(obs))
        rewards.append(float(reward))
        infos.append(_keep_info(info))
    acts = (
        np.asarray(actions, dtype=np.int64)
        if discrete
        else np.asarray(actions, dtype=np.float32).reshape(len(actions), -1)
    )
    return Trajectory(
        obs=np.asarray(observations, dtype=np.float32).reshape(len(observations), -1),
        acts=acts,
        rews=np.asarray(rewards, dtype=np.float32),
        infos=tuple(infos),
        terminal=bool(terminated),
        task=task,
        domain=domain,
        success=bool(info.get("is_success", False)),
    )


def collect_demos(
    expert: Any,
    name: str,
    *,
    n: int,
    seed: int,
    physics: Mapping[str, Any] | None = None,
    only_successful: bool = True,
    max_attempts: int | None = None,
    deterministic: bool = True,
    progress: bool = True,
) -> Demonstrations:
    """Run ``expert`` in task ``name`` and return ``n`` episodes as `Demonstrations`.

    Args:
        expert: an object with ``predict(obs, deterministic=...) -> (action, state)`` (see
            the module docstring; SB3 models with VecNormalize get normalized observations).
        name: a registered task, variants included (``door-friction4``).
        n: number of episodes to return (≥ 1).
        seed: episode i (i = 0, 1, … counting failed attempts) starts from
            ``reset(seed=seed + i)`` of ``make_env(name, seed=seed, physics=physics)``.
        physics: MuJoCo overrides on top of the task's own.
        only_successful: keep successful episodes only (by the task's success rule, i.e.
            ``info["is_success"]`` at the end of the episode).
        max_attempts: episodes to try at most when ``only_successful`` (default ``5 * n``);
            ignored otherwise (exactly ``n`` episodes are run).
        deterministic: passed to ``predict``.
        progress: show a tqdm progress bar.

    Returns:
        `Demonstrations` with expert = `expert_kind`, the seed, and ``env_spec`` =
        ``{env_id, horizon, obs_dim, act_dim, discrete, n_actions, act_low, act_high}``.
        Each trajectory holds obs ``(T+1, d)`` (raw, float32), acts, rews (true env
        reward), the finite scalar entries of each step's info (``success``, ``is_success``
        …), ``terminal`` and ``success``; its ``task`` is the base task (``door`` for
        ``door-friction4``), its domain the applied overrides, named after the variant
        (``door-friction4``), ``custom`` (caller's physics only) or ``default`` (none).

    Raises:
        ValueError: n ≤ 0, a negative seed, max_attempts < n, unknown env or bad physics.
        RuntimeError: fewer than ``n`` successful episodes within ``max_attempts`` (the
            message says how many succeeded out of how many attempts). Collection stops as
            soon as ``n`` can no longer be reached.
    """
    demos, _ = collect_with_stats(
        expert,
        name,
        n=n,
        seed=seed,
        physics=physics,
        only_successful=only_successful,
        max_attempts=max_attempts,
        deterministic=deterministic,
        progress=progress,
    )
    return demos


def evaluate_expert(
    expert: Any,
    name: str,
    *,
    n_episodes: int = 100,
    seed: int,
    physics: Mapping[str, Any] | None = None,
    deterministic: bool = True,
    progress: bool = False,
) -> dict[str, Any]:
    """The evaluation protocol of DESIGN §3: ``n_episodes`` episodes, episode i seeded
    ``seed + i`` (choose seeds disjoint from the training seeds).

    Returns:
        ``{"episodes", "success_rate", "return_mean", "return_std", "seconds",
        "seconds_per_episode", "seed", "episode_success", "episode_returns"}`` (success
        rate in [0, 1]; returns of the true env reward; the last two per episode).
    """
    demos, stats = collect_with_stats(
        expert,
        name,
        n=n_episodes,
        seed=seed,
        physics=physics,
        only_successful=False,
        deterministic=deterministic,
        progress=progress,
    )
    returns = demos.returns
    return {
        "episodes": len(demos),
        "success_rate": float(demos.success_rate),
        "return_mean": float(np.mean(returns)),
        "return_std": float(np.std(returns)),
        "seconds": stats.seconds,
        "seconds_per_episode": stats.seconds / max(1, stats.attempts),
        "seed": seed,
        "episode_success": [bool(x) for x in stats.successes_per_attempt],
        "episode_returns": [float(x) for x in stats.returns],
    }
