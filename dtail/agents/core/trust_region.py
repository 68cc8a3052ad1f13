"""A policy's trust region outside its learner: the KL of a step taken by any optimizer on
fixed sets of states, and a line search back toward where the step started (as TRPO's);
and the other tasks' KL that can bound a TRPO step of one task (`earlier_tasks_kl`)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np
import torch
from torch import nn

from dtail.agents.core.device import tensor
from dtail.agents.core.policy import Policy

if TYPE_CHECKING:
    from dtail.agents.core.tasks import TaskSet

__all__ = ["PolicyTrustRegion", "earlier_tasks_kl", "spaced"]


def spaced(rows: np.ndarray, most: int = 1024) -> np.ndarray:
    """At most `most` evenly spaced rows (all when there are fewer): the states a policy's
    KL or spread is measured on when every state would cost too much."""
    return rows if len(rows) <= most else rows[:: -(-len(rows) // most)]


def earlier_tasks_kl(
    policy: Policy, tasks: TaskSet, c: int, weight: float, device: torch.device | str
) -> Callable[[], torch.Tensor] | None:
    """`weight` · the mean over the tasks other than c of their policies' KL from now, on
    their demonstration states (up to 1024 evenly spaced each): a `trpo_update`
    `retention_kl` (None when there is no other task with demonstrations)."""
    held = []
    for s in tasks:
        if s.index != c and s.buffer is not None:
            x, mask = tensor(spaced(s.buffer.obs), device), tasks.masks[s.index]
            with torch.no_grad():
                held.append((x, s.index, mask, policy.distribution(x, s.index, mask)))
    if not held:
        return None

    def kl() -> torch.Tensor:
        terms = [policy.kl(d0, policy.distribution(x, j, m), m).mean() for x, j, m, d0 in held]
        return weight * torch.stack(terms).mean()

    return kl


class PolicyTrustRegion:
    """A step's KL of task c's policy on fixed sets of states, and a line search back toward
    the parameters it started from (DTAIL-GAN's `aux_max_kl`)."""

    def __init__(
        self,
        policy: Policy,
        c: int,
        mask: torch.Tensor,
        states: Sequence[np.ndarray],
        params: list[nn.Parameter],
    ) -> None:
        self.policy, self.c, self.mask, self.params = policy, c, mask, params
        self.xs = [tensor(x, params[0].device) for x in states]
        with torch.no_grad():
            self.start = [p.detach().clone() for p in params]
            self.before = [policy.distribution(x, c, mask) for x in self.xs]

    def kls(self) -> list[float]:
        """Mean KL(before ‖ now) of task c's policy on each set of states."""
        out = []
        with torch.no_grad():
            for x, before in zip(self.xs, self.before, strict=True):
                now = self.policy.distribution(x, self.c, self.mask)
                out.append(float(self.policy.kl(before, now, self.mask).mean()))
        return out

    def bound(
        self, max_kl: float | None, *, shrink: float = 0.5, steps: int = 10
    ) -> tuple[list[float], float]:
        """Scales the step taken since construction by shrink^k, the smallest k ≤ `steps`
        whose KL is at most `max_kl` on every set (none: the step is undone); None: leaves
        it. Returns (the KLs kept, the fraction of the step kept)."""
        kls = self.kls()
        if max_kl is None or max(kls) <= max_kl:
            return kls, 1.0
        with torch.no_grad():
            delta = [p.detach() - p0 for p, p0 in zip(self.params, self.start, strict=True)]
            fraction = 1.0
            for _ in range(steps):
                fraction *= shrink
                for p, p0, d in zip(self.params, self.start, delta, strict=True):
                    p.copy_(p0 + fraction * d)
                kls = self.kls()
                if max(kls) <= max_kl:
                    return kls, fraction
            for p, p0 in zip(self.params, self.start, strict=True):
                p.copy_(p0)
        return [0.0] * len(self.xs), 0.0
