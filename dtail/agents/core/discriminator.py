"""The discriminators: one D per task on actions, states or state–action pairs (padded), its
training step (BCE-with-logits in Rust, expert → 1, agent → 0, optional R1 penalty) and
the learned reward softplus(ℓ) / ℓ through `dtail.rewards`."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np
import torch
from torch import nn

from dtail import losses, rewards
from dtail.agents.core.device import tensor
from dtail.agents.core.learners import adam
from dtail.agents.core.networks import build_mlp, remap_linear_inputs
from dtail.agents.core.tasks import TaskSet
from dtail.features import mlp_forward

__all__ = ["Discriminators", "discriminator_step"]

INPUTS = ("action", "state", "state_action")


class Discriminators:
    """One discriminator D_c per task, each with its own Adam optimizer.

    Args:
        tasks: the agent's task set (padded sizes, action layout).
        inputs: "action" (D sees the action alone, as in the thesis), "state" (the state
            alone: imitation from observations, which does not ask the learner to repeat
            the expert's actions where its dynamics differ) or "state_action".
        hidden: D's hidden layers.
        activation: "tanh" or "relu".
        lr: Adam learning rate.
        device: where the discriminators live (`dtail.agents.core.device`).
    """

    def __init__(
        self,
        tasks: TaskSet,
        *,
        inputs: str,
        hidden: Sequence[int],
        activation: str,
        lr: float,
        device: torch.device | None = None,
    ) -> None:
        if inputs not in INPUTS:
            raise ValueError(f"disc_input must be one of {INPUTS}, got {inputs!r}")
        self.tasks = tasks
        self.kind = inputs
        self.hidden = tuple(hidden)
        self.activation = activation
        self.lr = lr
        self.device = device or torch.device("cpu")
        self.modules = nn.ModuleList()
        self.optimizers: list[torch.optim.Optimizer] = []

    def __getitem__(self, c: int) -> nn.Sequential:
        return self.modules[c]

    def __len__(self) -> int:
        return len(self.modules)

    def __iter__(self) -> Iterator[nn.Sequential]:
        return iter(self.modules)

    def width(self) -> int:
        t = self.tasks
        if self.kind == "action":
            return t.max_act
        if self.kind == "state":
            return t.max_obs
        return t.max_obs + t.max_act

    def new(self) -> nn.Sequential:
        """Appends a fresh discriminator for a new task (at the current padded width)."""
        d = build_mlp(self.width(), self.hidden, 1, activation=self.activation).to(self.device)
        self.modules.append(d)
        return d

    def grow(self, old_obs: int, old_act: int) -> None:
        """Re-lays the existing discriminators' inputs on the current padded sizes."""
        if self.kind == "action":
            positions = list(range(old_act))
        elif self.kind == "state":
            positions = list(range(old_obs))
        else:
            positions = list(range(old_obs)) + [self.tasks.max_obs + k for k in range(old_act)]
        for d in self.modules:
            remap_linear_inputs(d, self.width(), positions)

    def build_optimizers(self) -> None:
        self.optimizers = [adam(d.parameters(), lr=self.lr) for d in self.modules]

    def inputs(self, x: np.ndarray, a: np.ndarray, c: int) -> np.ndarray:
        """D's inputs for states x (already encoded) and normalized actions a of task c."""
        if self.kind == "state":
            return np.ascontiguousarray(x, dtype=np.float32)
        act = self.tasks.encode_actions(a, c)
        if self.kind == "action":
            return act
        return np.concatenate([x, act], axis=1)

    def torch_inputs(self, x: torch.Tensor, a: torch.Tensor, c: int) -> torch.Tensor:
        """The differentiable counterpart of `inputs` (for a generator's adversarial loss;
        not with "state" inputs, which the actions do not reach)."""
        if self.kind == "state":
            raise ValueError("a state-only discriminator gives an action no gradient")
        a = a.clamp(-1.0, 1.0) * self.tasks.masks[c].to(a.device)
        return a if self.kind == "action" else torch.cat([x, a], dim=1)

    def step(
        self,
        c: int,
        expert: np.ndarray,
        agent: np.ndarray,
        *,
        max_grad_norm: float | None,
        grad_penalty: float,
        max_accuracy: float = 1.0,
    ) -> dict[str, float]:
        """One training step of D_c (see `discriminator_step`)."""
        return discriminator_step(
            self.modules[c],
            self.optimizers[c],
            tensor(expert, self.device),
            tensor(agent, self.device),
            max_grad_norm=max_grad_norm,
            grad_penalty=grad_penalty,
            max_accuracy=max_accuracy,
        )

    def logits(self, inputs: np.ndarray, c: int) -> np.ndarray:
        """ℓ = D_c(inputs) (Rust forward)."""
        return mlp_forward(inputs, self.modules[c]).reshape(-1)

    def reward(self, inputs: np.ndarray, c: int, kind: str) -> np.ndarray:
        """The learner's reward: softplus(ℓ) ("gail") or ℓ ("airl")."""
        return rewards.from_logits(self.logits(inputs, c), kind)

    def state_dict(self) -> dict[str, Any]:
        return {
            "discriminators": [d.state_dict() for d in self.modules],
            "disc_optimizers": [o.state_dict() for o in self.optimizers],
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        for d, sd in zip(self.modules, state["discriminators"], strict=True):
            d.load_state_dict(sd)
        for o, sd in zip(self.optimizers, state["disc_optimizers"], strict=True):
            o.load_state_dict(sd)


def discriminator_step(
    disc: nn.Module,
    optimizer: torch.optim.Optimizer,
    expert: torch.Tensor,
    agent: torch.Tensor,
    *,
    max_grad_norm: float | None = None,
    grad_penalty: float = 0.0,
    max_accuracy: float = 1.0,
) -> dict[str, float]:
    """One BCE-with-logits step: expert inputs → 1, agent inputs → 0, plus an optional R1
    gradient penalty `grad_penalty · E‖∇ₓℓ(x_expert)‖²`. The step is skipped (D unchanged,
    `disc/skipped` 1) when D's accuracy on the batch is already above `max_accuracy`."""
    if grad_penalty > 0:
        expert = expert.clone().requires_grad_(True)
    logits_e = disc(expert).reshape(-1)
    logits_a = disc(agent).reshape(-1)
    with torch.no_grad():
        acc_e = float((logits_e > 0).float().mean())
        acc_a = float((logits_a < 0).float().mean())
    loss = losses.bce_with_logits(logits_e, torch.ones_like(logits_e)) + losses.bce_with_logits(
        logits_a, torch.zeros_like(logits_a)
    )
    skip = 0.5 * (acc_e + acc_a) > max_accuracy
    if grad_penalty > 0 and not skip:
        (grad,) = torch.autograd.grad(logits_e.sum(), expert, create_graph=True)
        loss = loss + grad_penalty * grad.pow(2).sum(dim=1).mean()
    if not skip:
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if max_grad_norm:
            nn.utils.clip_grad_norm_(disc.parameters(), max_grad_norm)
        optimizer.step()
    return {
        "disc/loss": float(loss.detach()),
        "disc/accuracy_expert": acc_e,
        "disc/accuracy_agent": acc_a,
        "disc/skipped": float(skip),
    }
