"""The learners of the adversarial agents' policies: PPO (clipped surrogate, as
stable-baselines3 computes it) and TRPO (natural gradient by conjugate gradient on the
KL's Fisher-vector products, then a backtracking line search, as sb3-contrib computes it;
the thesis's chapter-3 optimizer). Both take the batch as tensors and the policy as
functions, so they know nothing of tasks or padding."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
import torch
from torch import nn

__all__ = ["LR_SCHEDULES", "PPOStats", "adam", "ppo_update", "schedule_lr", "trpo_update"]

LR_SCHEDULES = ("constant", "linear")
"""The learning-rate schedules: constant, or decaying linearly to 0."""


def adam(
    params: Iterable[nn.Parameter], *, lr: float, weight_decay: float = 0.0
) -> torch.optim.Adam:
    """Adam with torch's fused kernel, which steps the agents' many small tensors about 4×
    faster than the default on CPU (docs/benchmarks.md); the default where fusing is not
    supported (e.g. parameters on a device without a fused kernel)."""
    params = list(params)
    try:
        return torch.optim.Adam(params, lr=lr, weight_decay=weight_decay, fused=True)
    except (RuntimeError, TypeError):
        return torch.optim.Adam(params, lr=lr, weight_decay=weight_decay)


def schedule_factor(remaining: float, schedule: str) -> float:
    """A step size's factor: 1 (``"constant"``), or `remaining` (the fraction of the run
    still to go, floored at 0) for ``"linear"``."""
    return max(remaining, 0.0) if schedule == "linear" else 1.0


def schedule_lr(
    optimizer: torch.optim.Optimizer, base: float, remaining: float, schedule: str
) -> None:
    """Sets every group's rate: `base` × `schedule_factor(remaining, schedule)`."""
    frac = schedule_factor(remaining, schedule)
    for group in optimizer.param_groups:
        group["lr"] = base * frac


@dataclass
class PPOStats:
    """Averages over one PPO update."""

    policy_loss: float
    value_loss: float
    entropy: float
    approx_kl: float
    clip_fraction: float
    extra: dict[str, float] = field(default_factory=dict)
    """The learner's further scalars (e.g. TRPO's demonstration term), logged under its name."""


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
    stats: dict[str, list[float]] = {"pg": [], "vf": [], "ent": [], "kl": [], "clip": []}
    for _ in range(n_epochs):
        perm = torch.from_numpy(rng.permutation(n)).to(inputs.device)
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


def _flat_grad(
    y: torch.Tensor,
    params: Sequence[nn.Parameter],
    *,
    create_graph: bool = False,
    retain_graph: bool | None = None,
) -> torch.Tensor:
    grads = torch.autograd.grad(
        y, params, create_graph=create_graph, retain_graph=retain_graph, allow_unused=True
    )
    flat = [
        (torch.zeros_like(p) if g is None else g).reshape(-1)
        for g, p in zip(grads, params, strict=True)
    ]
    return torch.cat(flat)


def _conjugate_gradient(
    fvp: Callable[[torch.Tensor], torch.Tensor], b: torch.Tensor, iters: int
) -> torch.Tensor:
    """x ≈ F⁻¹ b by conjugate gradient with Fisher-vector products `fvp`."""
    x = torch.zeros_like(b)
    r = b.clone()
    p = b.clone()
    rr = r @ r
    for _ in range(iters):
        fp = fvp(p)
        alpha = rr / (p @ fp + 1e-10)
        x += alpha * p
        r -= alpha * fp
        rr_new = r @ r
        if rr_new < 1e-10:
            break
        p = r + (rr_new / rr) * p
        rr = rr_new
    return x


def trpo_update(
    *,
    distribution: Callable[[torch.Tensor], tuple[torch.Tensor, ...]],
    log_prob: Callable[[tuple[torch.Tensor, ...], torch.Tensor], torch.Tensor],
    kl: Callable[[tuple[torch.Tensor, ...], tuple[torch.Tensor, ...]], torch.Tensor],
    entropy: Callable[[tuple[torch.Tensor, ...]], torch.Tensor],
    actor_parameters: Sequence[nn.Parameter],
    value: Callable[[torch.Tensor], torch.Tensor],
    critic_parameters: Sequence[nn.Parameter],
    critic_optimizer: torch.optim.Optimizer,
    inputs: torch.Tensor,
    critic_inputs: torch.Tensor,
    actions: torch.Tensor,
    old_log_probs: torch.Tensor,
    advantages: torch.Tensor,
    returns: torch.Tensor,
    rng: np.random.Generator,
    max_kl: float,
    cg_iters: int,
    cg_damping: float,
    line_search_shrink: float,
    line_search_steps: int,
    critic_epochs: int,
    batch_size: int,
    max_grad_norm: float,
    demo_objective: Callable[[], torch.Tensor] | None = None,
    ent_coef: float = 0.0,
    retention_kl: Callable[[], torch.Tensor] | None = None,
) -> PPOStats:
    """One TRPO step of the actor and `critic_epochs` Adam epochs of the critic.

    `distribution(inputs)` returns the policy's distribution parameters (e.g. mean and
    log σ, or logits); `log_prob(params, actions)`, `kl(old, new)` (per sample) and
    `entropy(params)` are computed from them. Advantages are normalized over the batch.
    `demo_objective()`, if given, is added to the surrogate that the natural-gradient step
    ascends and the line search must improve (DAPG's augmented gradient, Rajeswaran et al.
    2018: a weighted log-likelihood of demonstration pairs); the trust region is still the
    KL on the rollout's states. `ent_coef` > 0 adds ``ent_coef · mean entropy`` to that
    surrogate as well (OpenAI Baselines' `entcoeff` in TRPO); at 0 nothing is added.
    `retention_kl()`, if given, is a (weighted) KL of the policy on other states from where
    it was before this step; it is added to the rollout's KL that bounds the step, in the
    Fisher the step direction comes from and in the line search's check, so the step
    avoids the directions that move those states' actions.
    """
    with torch.no_grad():
        old = tuple(t.detach() for t in distribution(inputs))
    adv = (advantages - advantages.mean()) / (advantages.std() + 1e-8)
    params = list(actor_parameters)

    def surrogate() -> tuple[torch.Tensor, tuple[torch.Tensor, ...]]:
        new = distribution(inputs)
        objective = (torch.exp(log_prob(new, actions) - old_log_probs) * adv).mean()
        if demo_objective is not None:
            objective = objective + demo_objective()
        if ent_coef:
            objective = objective + ent_coef * entropy(new).mean()
        return objective, new

    def bounded_kl(new: tuple[torch.Tensor, ...]) -> torch.Tensor:
        total = kl(old, new).mean()
        return total if retention_kl is None else total + retention_kl()

    loss, new = surrogate()
    g = _flat_grad(loss, params, retain_graph=True)
    kl_grad = _flat_grad(bounded_kl(new), params, create_graph=True)

    def fvp(v: torch.Tensor) -> torch.Tensor:
        return _flat_grad(kl_grad @ v, params, retain_graph=True) + cg_damping * v

    step_dir = _conjugate_gradient(fvp, g, cg_iters)
    shs = 0.5 * step_dir @ fvp(step_dir)
    step = torch.sqrt(2 * max_kl / (shs + 1e-10)) * step_dir
    flat_old = torch.cat([p.detach().reshape(-1) for p in params])

    def assign(flat: torch.Tensor) -> None:
        offset = 0
        with torch.no_grad():
            for p in params:
                n = p.numel()
                p.copy_(flat[offset : offset + n].view_as(p))
                offset += n

    accepted, kl_value, scale = False, 0.0, 1.0
    extra: dict[str, float] = {}
    with torch.no_grad():
        for _ in range(line_search_steps):
            assign(flat_old + scale * step)
            new_loss, trial = surrogate()
            kl_value = float(bounded_kl(trial))
            if kl_value <= max_kl and new_loss > loss:
                accepted = True
                break
            scale *= line_search_shrink
        if not accepted:
            assign(flat_old)
            kl_value = 0.0
        ent = float(entropy(distribution(inputs)).mean())
        if demo_objective is not None:
            extra["demo_objective"] = float(demo_objective())
        if retention_kl is not None:
            extra["retention_kl"] = float(retention_kl())
    n = inputs.shape[0]
    vfs = []
    for _ in range(critic_epochs):
        perm = torch.from_numpy(rng.permutation(n)).to(inputs.device)
        for start in range(0, n, batch_size):
            idx = perm[start : start + batch_size]
            vf = (returns[idx] - value(critic_inputs[idx])).pow(2).mean()
            critic_optimizer.zero_grad(set_to_none=True)
            vf.backward()
            nn.utils.clip_grad_norm_(critic_parameters, max_grad_norm)
            critic_optimizer.step()
            vfs.append(float(vf.detach()))
    return PPOStats(
        policy_loss=-float(loss.detach()),
        value_loss=float(np.mean(vfs)) if vfs else 0.0,
        entropy=ent,
        approx_kl=kl_value,
        clip_fraction=float(scale if accepted else 0.0),
        extra=extra,
    )
