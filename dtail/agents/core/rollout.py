"""On-policy rollouts over a pool of Gymnasium envs."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from dtail.agents.core.envpool import EnvPool

__all__ = ["Rollout", "collect_rollout", "with_absorbing"]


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


def collect_rollout(
    envs: EnvPool,
    *,
    reset_seeds: Sequence[int],
    n_steps: int,
    encode: Callable[[np.ndarray], np.ndarray],
    act: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]],
    value: Callable[[np.ndarray], np.ndarray],
    to_env_action: Callable[[np.ndarray], np.ndarray],
) -> Rollout:
    """Rolls the policy out for `n_steps` in every env, each reset with its seed first.

    Args:
        envs: the env pool (`dtail.agents.core.envpool`: in this process or in workers).
        reset_seeds: one reset seed per env (a rollout is a deterministic function of these,
            the policy and the torch generator state).
        n_steps: steps per env.
        encode: raw observations (n_envs, obs_dim) → network inputs.
        act: inputs → (sampled actions, their log-probabilities, values).
        value: inputs → values (for bootstrapping truncated episodes).
        to_env_action: a sampled action → what the env receives.
    """
    n = envs.n
    raw = envs.reset(reset_seeds)
    x = encode(raw)
    starts = np.ones(n, dtype=np.float32)
    step_index = np.zeros(n, dtype=np.int64)
    ep_ret = np.zeros(n)
    buf_in, buf_act, buf_lp, buf_v, buf_start, buf_t, buf_trunc = [], [], [], [], [], [], []
    buf_term: list[np.ndarray] = []
    returns: list[float] = []
    successes: list[bool] = []
    for _ in range(n_steps):
        a, lp, v = act(x)
        buf_in.append(x)
        buf_act.append(a)
        buf_lp.append(lp)
        buf_v.append(v)
        buf_start.append(starts.copy())
        buf_t.append(step_index.copy())
        out = envs.step([to_env_action(a[e]) for e in range(n)])
        ep_ret += out.rewards
        ended = out.terminated | out.truncated
        for e in np.flatnonzero(ended):
            returns.append(float(ep_ret[e]))
            successes.append(bool(out.successes[e]))
        ep_ret[ended] = 0.0
        done = ended.astype(np.float32)
        trunc_v = np.zeros(n, dtype=np.float32)
        if out.final_obs:
            idx = sorted(out.final_obs)
            trunc_v[idx] = value(encode(np.stack([out.final_obs[e] for e in idx])))
        buf_trunc.append(trunc_v)
        buf_term.append(out.terminated.astype(np.float32))
        raw = out.obs.astype(raw.dtype, copy=False)
        x = encode(raw)
        starts = done
        step_index = np.where(done > 0, 0, step_index + 1)
    return Rollout(
        inputs=np.stack(buf_in),
        actions=np.stack(buf_act),
        log_probs=np.stack(buf_lp),
        values=np.stack(buf_v),
        episode_starts=np.stack(buf_start),
        steps=np.stack(buf_t),
        truncated_value=np.stack(buf_trunc),
        terminated=np.stack(buf_term),
        last_inputs=x,
        last_done=starts,
        episode_returns=returns,
        episode_successes=successes,
    )


def with_absorbing(
    rew: np.ndarray, ro: Rollout, r_abs: float | np.ndarray, *, gamma: float, scale: float = 1.0
) -> np.ndarray:
    """`rew` `(n_steps, n_envs)` with each terminal step's absorbing-state value added:
    γ/(1 − γ)·r_abs, times `scale` (the reward normalization's factor, so that the
    absorbing state is paid in the same units as the steps). `r_abs`: one value for every
    terminal step, or one per step `(n_steps, n_envs)` (`absorbing_value: hold`)."""
    k = np.float32(scale * gamma / (1.0 - gamma))
    return rew + ro.terminated * (k * np.asarray(r_abs, dtype=np.float32))
