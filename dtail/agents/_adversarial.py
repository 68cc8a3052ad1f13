"""Machinery shared by the adversarial agents: MLP builders, growing layers for padding,
on-policy rollouts over a pool of envs, the discriminator step and the PPO update.

Everything on the hot path goes through dtail's Rust core: inputs are built by
`dtail.features.build_inputs`, rollout forwards by `dtail.features.mlp_forward`, rewards by
`dtail.rewards.from_logits`, advantages by `dtail.rl.gae`, the discriminator loss by
`dtail.losses.bce_with_logits`.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from torch import nn

from dtail import losses

__all__ = [
    "PPOStats",
    "Rollout",
    "build_mlp",
    "collect_rollout",
    "discriminator_step",
    "grow_linear_out",
    "ppo_update",
    "remap_linear_inputs",
]

_ACT: dict[str, type[nn.Module]] = {"tanh": nn.Tanh, "relu": nn.ReLU}


def build_mlp(
    n_in: int, hidden: Sequence[int], n_out: int, *, activation: str = "tanh"
) -> nn.Sequential:
    """Linear–activation stack `n_in → hidden… → n_out` (no activation on the output)."""
    if activation not in _ACT:
        raise ValueError(f"activation must be one of {sorted(_ACT)}, got {activation!r}")
    layers: list[nn.Module] = []
    sizes = [n_in, *hidden]
    for a, b in itertools.pairwise(sizes):
        layers += [nn.Linear(a, b), _ACT[activation]()]
    layers.append(nn.Linear(sizes[-1], n_out))
    return nn.Sequential(*layers)


def remap_linear_inputs(seq: nn.Sequential, n_in: int, positions: list[int]) -> None:
    """Re-lays the first Linear layer of `seq` on `n_in` inputs: old input column j moves to
    `positions[j]`, new columns get zero weights, so the network computes exactly the same
    function on the zero-padded inputs."""
    lin = seq[0]
    assert isinstance(lin, nn.Linear) and len(positions) == lin.in_features
    if n_in == lin.in_features and positions == list(range(n_in)):
        return
    new = nn.Linear(n_in, lin.out_features, bias=lin.bias is not None)
    with torch.no_grad():
        new.weight.zero_()
        new.weight[:, positions] = lin.weight
        if lin.bias is not None:
            new.bias.copy_(lin.bias)
    seq[0] = new


def grow_linear_out(seq: nn.Sequential, n_out: int, *, init_scale: float = 0.01) -> None:
    """Adds outputs to the last Linear layer of `seq` (new rows small and random)."""
    lin = seq[-1]
    assert isinstance(lin, nn.Linear)
    if n_out == lin.out_features:
        return
    if n_out < lin.out_features:
        raise ValueError(f"cannot shrink a layer from {lin.out_features} to {n_out} outputs")
    new = nn.Linear(lin.in_features, n_out, bias=lin.bias is not None)
    with torch.no_grad():
        new.weight.normal_(0.0, init_scale)
        new.weight[: lin.out_features] = lin.weight
        if lin.bias is not None:
            new.bias.zero_()
            new.bias[: lin.out_features] = lin.bias
    seq[-1] = new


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
    envs: Sequence[gym.Env[Any, Any]],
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
        envs: the env pool.
        reset_seeds: one reset seed per env (a rollout is a deterministic function of these,
            the policy and the torch generator state).
        n_steps: steps per env.
        encode: raw observations (n_envs, obs_dim) → network inputs.
        act: inputs → (sampled actions, their log-probabilities, values).
        value: inputs → values (for bootstrapping truncated episodes).
        to_env_action: a sampled action → what the env receives.
    """
    n = len(envs)
    raw = np.stack([env.reset(seed=int(s))[0] for env, s in zip(envs, reset_seeds, strict=True)])
    x = encode(raw)
    starts = np.ones(n, dtype=np.float32)
    step_index = np.zeros(n, dtype=np.int64)
    ep_ret = np.zeros(n)
    buf_in, buf_act, buf_lp, buf_v, buf_start, buf_t, buf_trunc = [], [], [], [], [], [], []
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
        next_raw = np.empty_like(raw)
        trunc_obs: list[tuple[int, np.ndarray]] = []
        done = np.zeros(n, dtype=np.float32)
        for e, env in enumerate(envs):
            o, r, terminated, truncated, info = env.step(to_env_action(a[e]))
            ep_ret[e] += float(r)
            if terminated or truncated:
                returns.append(float(ep_ret[e]))
                successes.append(bool(info.get("is_success", False)))
                ep_ret[e] = 0.0
                if truncated and not terminated:
                    trunc_obs.append((e, np.asarray(o)))
                o, _ = env.reset()
                done[e] = 1.0
            next_raw[e] = o
        trunc_v = np.zeros(n, dtype=np.float32)
        if trunc_obs:
            idx = [e for e, _ in trunc_obs]
            trunc_v[idx] = value(encode(np.stack([o for _, o in trunc_obs])))
        buf_trunc.append(trunc_v)
        raw = next_raw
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
        last_inputs=x,
        last_done=starts,
        episode_returns=returns,
        episode_successes=successes,
    )


def discriminator_step(
    disc: nn.Module,
    optimizer: torch.optim.Optimizer,
    expert: torch.Tensor,
    agent: torch.Tensor,
    *,
    max_grad_norm: float | None = None,
    grad_penalty: float = 0.0,
) -> dict[str, float]:
    """One BCE-with-logits step: expert inputs → 1, agent inputs → 0, plus an optional R1
    gradient penalty `grad_penalty · E‖∇ₓℓ(x_expert)‖²`."""
    if grad_penalty > 0:
        expert = expert.clone().requires_grad_(True)
    logits_e = disc(expert).reshape(-1)
    logits_a = disc(agent).reshape(-1)
    loss = losses.bce_with_logits(logits_e, torch.ones_like(logits_e)) + losses.bce_with_logits(
        logits_a, torch.zeros_like(logits_a)
    )
    if grad_penalty > 0:
        (grad,) = torch.autograd.grad(logits_e.sum(), expert, create_graph=True)
        loss = loss + grad_penalty * grad.pow(2).sum(dim=1).mean()
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    if max_grad_norm:
        nn.utils.clip_grad_norm_(disc.parameters(), max_grad_norm)
    optimizer.step()
    with torch.no_grad():
        return {
            "disc/loss": float(loss),
            "disc/accuracy_expert": float((logits_e > 0).float().mean()),
            "disc/accuracy_agent": float((logits_a < 0).float().mean()),
        }


@dataclass
class PPOStats:
    """Averages over one PPO update."""

    policy_loss: float
    value_loss: float
    entropy: float
    approx_kl: float
    clip_fraction: float


def ppo_update(
    *,
    evaluate: Callable[
        [torch.Tensor, torch.Tensor, torch.Tensor], tuple[torch.Tensor, torch.Tensor, torch.Tensor]
    ],
    parameters: Sequence[nn.Parameter],
    optimizer: torch.optim.Optimizer,
    inputs: torch.Tensor,
    critic_inputs: torch.Tensor,
    actions: torch.Tensor,
    old_log_probs: torch.Tensor,
    advantages: torch.Tensor,
    returns: torch.Tensor,
    rng: np.random.Generator,
    n_epochs: int,
    batch_size: int,
    clip_range: float,
    ent_coef: float,
    vf_coef: float,
    max_grad_norm: float,
    target_kl: float | None = None,
    extra_loss: Callable[[], torch.Tensor] | None = None,
) -> PPOStats:
    """The clipped-surrogate PPO update (as stable-baselines3 computes it: advantages
    normalized per minibatch, unclipped value loss).

    `evaluate(inputs, critic_inputs, actions)` returns (log_probs, entropy, values);
    `extra_loss()`, if given, is added to every minibatch's loss (e.g. a distillation term).
    """
    n = inputs.shape[0]
    stats = {"pg": [], "vf": [], "ent": [], "kl": [], "clip": []}
    for _ in range(n_epochs):
        perm = torch.from_numpy(rng.permutation(n))
        kls = []
        for start in range(0, n, batch_size):
            idx = perm[start : start + batch_size]
            lp, ent, v = evaluate(inputs[idx], critic_inputs[idx], actions[idx])
            adv = advantages[idx]
            if len(idx) > 1:
                adv = (adv - adv.mean()) / (adv.std() + 1e-8)
            log_ratio = lp - old_log_probs[idx]
            ratio = log_ratio.exp()
            pg = -torch.min(adv * ratio, adv * ratio.clamp(1 - clip_range, 1 + clip_range)).mean()
            vf = (returns[idx] - v).pow(2).mean()
            loss = pg + vf_coef * vf - ent_coef * ent.mean()
            if extra_loss is not None:
                loss = loss + extra_loss()
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            nn.utils.clip_grad_norm_(parameters, max_grad_norm)
            optimizer.step()
            with torch.no_grad():
                kl = float(((ratio - 1) - log_ratio).mean())
                stats["pg"].append(float(pg))
                stats["vf"].append(float(vf))
                stats["ent"].append(float(ent.mean()))
                stats["kl"].append(kl)
                stats["clip"].append(float(((ratio - 1).abs() > clip_range).float().mean()))
                kls.append(kl)
        if target_kl is not None and np.mean(kls) > 1.5 * target_kl:
            break
    return PPOStats(
        policy_loss=float(np.mean(stats["pg"])),
        value_loss=float(np.mean(stats["vf"])),
        entropy=float(np.mean(stats["ent"])),
        approx_kl=float(np.mean(stats["kl"])),
        clip_fraction=float(np.mean(stats["clip"])),
    )
