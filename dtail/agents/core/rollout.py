"""On-policy rollouts over a pool of Gymnasium envs."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from dtail.agents.core.envpool import EnvPool, reset_envs, step_envs

__all__ = ["Actor", "Rollout", "collect_rollout", "with_absorbing"]


@dataclass
class Rollout:
    """One on-policy rollout of `n_steps` steps in each of `n_envs` envs.

    `inputs` are the policy's network inputs (normalized, padded states); `actions` the
    sampled (unclipped, normalized, padded) actions; arrays are `(n_steps, n_envs, ...)`.
    """

    inputs: np.ndarray
    actions: np.ndarray
    log_probs: np.ndarray
    values: np.ndarray
    episode_starts: np.ndarray
    steps: np.ndarray
    truncated_value: np.ndarray
    """γ-less value of the final state where an episode was truncated (0 elsewhere)."""
    terminated: np.ndarray
    """1.0 where the step ended its episode by termination (not by truncation), else 0.0:
    where an absorbing state follows (`AlignmentConfig.absorbing`)."""
    last_inputs: np.ndarray
    last_done: np.ndarray
    episode_returns: list[float]
    episode_successes: list[bool]

    @property
    def n_transitions(self) -> int:
        return int(self.inputs.shape[0] * self.inputs.shape[1])

    def flat(self, name: str) -> np.ndarray:
        """A `(n_steps, n_envs, ...)` field as `(n_steps * n_envs, ...)`."""
        arr = getattr(self, name)
        return arr.reshape(arr.shape[0] * arr.shape[1], *arr.shape[2:])


@dataclass(frozen=True)
class Actor:
    """The policy of one task as a rollout uses it: four picklable callables (module-level
    functions or an `nn.Module`'s methods, bound with `functools.partial`), so that an env
    worker can roll out with the same policy and the same noise as this process."""

    encode: Callable[[np.ndarray], np.ndarray]
    """Raw observations (n, obs_dim) → network inputs."""
    act: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]
    """(inputs, noise) → (sampled actions, their log-probabilities, values)."""
    value: Callable[[np.ndarray], np.ndarray]
    """Inputs → values (for bootstrapping truncated episodes)."""
    to_env_action: Callable[[np.ndarray], np.ndarray]
    """A sampled action → what the env receives."""


def collect_rollout(
    envs: EnvPool,
    actor: Actor,
    *,
    reset_seeds: Sequence[int],
    n_steps: int,
    noise: np.ndarray,
) -> Rollout:
    """Rolls the policy out for `n_steps` in every env, each reset with its seed first.

    Each process of the pool rolls out its own chunk of envs (`EnvPool.run`) and the chunks
    are joined in env order, so the rollout is the same whether the envs live in this
    process or in workers: a deterministic function of the seeds, the policy and `noise`.

    Args:
        envs: the env pool (`dtail.agents.core.envpool`: in this process or in workers).
        actor: the policy (`Actor`).
        reset_seeds: one reset seed per env.
        n_steps: steps per env.
        noise: `(n_steps, n_envs, ...)`: what `actor.act` turns into env i's sample at step
            t (the policy's `noise`).
    """
    if len(reset_seeds) != envs.n or noise.shape[:2] != (n_steps, envs.n):
        raise ValueError(
            f"expected {envs.n} reset seeds and noise of shape ({n_steps}, {envs.n}, ...), "
            f"got {len(reset_seeds)} and {noise.shape}"
        )
    seeds = [int(s) for s in reset_seeds]
    parts: list[tuple[Rollout, list[int]]] = envs.run(
        _roll_out_chunk, [(actor, seeds[a:b], n_steps, noise[:, a:b]) for a, b in envs.bounds]
    )
    if len(parts) == 1:
        return parts[0][0]
    # episode endings in the order one process would have seen them: by step, then env
    ends = sorted(
        (t, a + e, ret, ok)
        for (ro, steps), (a, _) in zip(parts, envs.bounds, strict=True)
        for (t, e), ret, ok in zip(steps, ro.episode_returns, ro.episode_successes, strict=True)
    )
    ros = [ro for ro, _ in parts]

    def cat(name: str, axis: int) -> np.ndarray:
        return np.concatenate([getattr(ro, name) for ro in ros], axis=axis)

    return Rollout(
        **{f: cat(f, 1) for f in _STEP_FIELDS},
        last_inputs=cat("last_inputs", 0),
        last_done=cat("last_done", 0),
        episode_returns=[x[2] for x in ends],
        episode_successes=[x[3] for x in ends],
    )


_STEP_FIELDS = (
    "inputs",
    "actions",
    "log_probs",
    "values",
    "episode_starts",
    "steps",
    "truncated_value",
    "terminated",
)
"""The `(n_steps, n_envs, ...)` fields of a `Rollout`."""


def _roll_out_chunk(
    envs: Sequence[gym.Env[Any, Any]],
    actor: Actor,
    seeds: list[int],
    n_steps: int,
    noise: np.ndarray,
) -> tuple[Rollout, list[tuple[int, int]]]:
    """The rollout of one process's envs, and the (step, env) of each episode ending."""
    n = len(envs)
    raw = reset_envs(envs, seeds)
    x = actor.encode(raw)
    starts = np.ones(n, dtype=np.float32)
    step_index = np.zeros(n, dtype=np.int64)
    ep_ret = np.zeros(n)
    buf: dict[str, list[np.ndarray]] = {f: [] for f in _STEP_FIELDS}
    returns: list[float] = []
    successes: list[bool] = []
    ended_at: list[tuple[int, int]] = []
    for t in range(n_steps):
        a, lp, v = actor.act(x, noise[t])
        buf["inputs"].append(x)
        buf["actions"].append(a)
        buf["log_probs"].append(lp)
        buf["values"].append(v)
        buf["episode_starts"].append(starts.copy())
        buf["steps"].append(step_index.copy())
        out = step_envs(envs, list(actor.to_env_action(a)))  # one call for the chunk's rows
        ep_ret += out.rewards
        ended = out.terminated | out.truncated
        for e in np.flatnonzero(ended):
            returns.append(float(ep_ret[e]))
            successes.append(bool(out.successes[e]))
            ended_at.append((t, int(e)))
        ep_ret[ended] = 0.0
        done = ended.astype(np.float32)
        trunc_v = np.zeros(n, dtype=np.float32)
        if out.final_obs:
            idx = sorted(out.final_obs)
            trunc_v[idx] = actor.value(actor.encode(np.stack([out.final_obs[e] for e in idx])))
        buf["truncated_value"].append(trunc_v)
        buf["terminated"].append(out.terminated.astype(np.float32))
        raw = out.obs.astype(raw.dtype, copy=False)
        x = actor.encode(raw)
        starts = done
        step_index = np.where(done > 0, 0, step_index + 1)
    ro = Rollout(
        **{f: np.stack(v) for f, v in buf.items()},
        last_inputs=x,
        last_done=starts,
        episode_returns=returns,
        episode_successes=successes,
    )
    return ro, ended_at


def with_absorbing(
    rew: np.ndarray, ro: Rollout, r_abs: float | np.ndarray, *, gamma: float, scale: float = 1.0
) -> np.ndarray:
    """`rew` `(n_steps, n_envs)` with each terminal step's absorbing-state value added:
    γ/(1 − γ)·r_abs, times `scale` (the reward normalization's factor, so that the
    absorbing state is paid in the same units as the steps). `r_abs`: one value for every
    terminal step, or one per step `(n_steps, n_envs)` (`absorbing_value: hold`)."""
    k = np.float32(scale * gamma / (1.0 - gamma))
    return rew + ro.terminated * (k * np.asarray(r_abs, dtype=np.float32))
