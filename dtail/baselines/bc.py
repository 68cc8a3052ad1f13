"""Behaviour cloning on the agents' policy network: the baseline every imitation table
needs (DESIGN §4.3). The same E → G network as the adversarial agents, over the same
zero-padded task set, fitted to the demonstrations alone: mean squared error of the mean
action for Box tasks, negative log-likelihood of the expert's action for Discrete ones.

Three uses, one class:
- `BC(task, demos).train(epochs)` — BC per task;
- `.finetune(target, demos, epochs=...)` — the same network fitted to a second task after
  the first (BC's own forgetting);
- `.add_task(target, demos)` then `.train(epochs)` — BC on both tasks' demonstrations jointly.
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch

from dtail.agents.core import Policy, TaskSet, as_task_ref
from dtail.agents.core.base import check_agent_seed
from dtail.agents.core.checkpoint import (
    demos_bytes,
    demos_from_bytes,
    read_checkpoint,
    require_keys,
    restoring,
    write_checkpoint,
)
from dtail.agents.core.config import ConfigDict
from dtail.agents.core.device import DEVICES, is_device_name, resolve_device, tensor
from dtail.agents.core.learners import LR_SCHEDULES, adam, schedule_lr
from dtail.agents.core.policy import PolicyPredictor
from dtail.data import Demonstrations

__all__ = ["BC", "BCConfig"]

_FORMAT = "dtail.BC"


@dataclass
class BCConfig(ConfigDict):
    _label: ClassVar[str] = "BC"

    """Hyper-parameters of BC (network sizes: the adversarial agents' defaults)."""

    embedding_dim: int = 64
    """Size of the embedding layer E's output."""
    embedding_hidden: tuple[int, ...] = (64, 64)
    """Hidden layers of E."""
    generator_hidden: tuple[int, ...] = (64,)
    """Hidden layers of G."""
    activation: str = "tanh"
    """Hidden activation: tanh or relu."""
    task_heads: bool = False
    """One G per task on the shared E (as DTAIL-GAN's `task_heads`)."""
    lr: float = 1e-3
    """Adam learning rate."""
    lr_schedule: str = "constant"
    """"constant", or "linear": the rate decays from `lr` to 0 over each `train` call, so the
    fit ends at a minimum rather than wherever Adam's last steps left it."""
    batch_size: int = 256
    """Demonstration pairs per minibatch (per task)."""
    weight_decay: float = 0.0
    """Adam weight decay."""
    obs_norm_epsilon: float = 1e-4
    """Added to the demos' state variance before normalizing."""
    obs_clip: float = 10.0
    """Normalized states are clipped to ±obs_clip."""
    device: str = "cpu"
    """Where the network trains: "cpu", "cuda", "cuda:N" or "auto" (see
    `dtail.agents.core.device`)."""

    def __post_init__(self) -> None:
        super().__post_init__()  # every field against its annotation (ConfigDict)
        for name in ("embedding_hidden", "generator_hidden"):
            setattr(self, name, tuple(int(v) for v in getattr(self, name)))
        if self.activation not in ("tanh", "relu"):
            raise ValueError(f"activation must be tanh or relu, got {self.activation!r}")
        if self.lr_schedule not in LR_SCHEDULES:
            raise ValueError(f"lr_schedule must be constant or linear, got {self.lr_schedule!r}")
        for name in ("embedding_dim", "batch_size"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v <= 0:
                raise ValueError(f"{name} must be a positive int, got {v!r}")
        if not self.lr > 0:
            raise ValueError(f"lr must be > 0, got {self.lr!r}")
        if not is_device_name(self.device):
            raise ValueError(f"device must be one of {DEVICES}, got {self.device!r}")
        for name in ("weight_decay", "obs_norm_epsilon", "obs_clip"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")


class BC(PolicyPredictor):
    """Behaviour cloning (see the module docstring).

    Args:
        task: a dtail env name, ``{"name": ..., "physics": {...}}`` or a Gymnasium env.
        demos: demonstrations of the task.
        config: `BCConfig` or a mapping; None: defaults.
        seed: seeds initialization and minibatch order.
    """

    def __init__(
        self,
        task: Any,
        demos: Demonstrations,
        *,
        config: BCConfig | Mapping[str, Any] | None = None,
        seed: int,
    ) -> None:
        if isinstance(config, Mapping):
            config = BCConfig.from_dict(config)
        self.config = config or BCConfig()
        self.seed = seed = check_agent_seed(seed)
        c = self.config
        self.device = resolve_device(c.device)
        torch.manual_seed(seed)
        self._rng = np.random.default_rng(seed)
        self.tasks = TaskSet(
            seed=seed, obs_norm_epsilon=c.obs_norm_epsilon, obs_clip=c.obs_clip, allow_discrete=True
        )
        self.tasks.add(task, demos)
        self.policy = Policy(
            n_obs=self.tasks.max_obs,
            n_act=self.tasks.max_act,
            embedding_dim=c.embedding_dim,
            embedding_hidden=c.embedding_hidden,
            generator_hidden=c.generator_hidden,
            critic_hidden=(),
            activation=c.activation,
            log_std_init=-0.5,
            task_heads=c.task_heads,
            discrete=self.tasks.discrete,
        ).to(self.device)
        self.epochs: list[int] = [0]
        """Epochs trained, per task."""
        self.losses: list[dict[str, float]] = []
        """Per epoch: the mean training loss of each task trained."""
        self.wall_time_s = 0.0
        """Seconds spent in `train`."""
        self._build_optimizer()

    def _build_optimizer(self) -> None:
        c = self.config
        self.optimizer = adam(self.policy.actor_parameters(), lr=c.lr, weight_decay=c.weight_decay)

    def add_task(self, task: Any, demos: Demonstrations) -> int:
        """Adds a task (zero-padded; named `ValueError` for one the network cannot share,
        e.g. Discrete actions beside Box ones) and returns its index."""
        ref = as_task_ref(task)
        if any(s.ref == ref for s in self.tasks):
            raise ValueError(f"task {ref.name!r} is already known")
        old_obs, old_act = self.tasks.max_obs, self.tasks.max_act
        slot = self.tasks.add(ref, demos)
        self.policy.grow(old_obs, old_act, self.tasks.max_obs, self.tasks.max_act)
        self.epochs.append(0)
        self._build_optimizer()
        return slot.index

    def _loss(self, c: int, x: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        mask = self.tasks.masks[c].to(x.device)
        dist = self.policy.distribution(x, c, mask)
        if self.tasks.discrete:
            return -self.policy.log_prob(dist, a, mask).mean()
        return ((dist[0] - a).pow(2) * mask).sum(1).mean()

    def train(self, epochs: int, *, tasks: Sequence[Any] | None = None) -> BC:
        """`epochs` passes over the demonstrations of `tasks` (default: every task known,
        jointly: each minibatch step sums one minibatch of every task's loss)."""
        if isinstance(epochs, bool) or not isinstance(epochs, int) or epochs <= 0:
            raise ValueError(f"epochs must be a positive int, got {epochs!r}")
        idx = (
            [self.tasks.index(t) for t in tasks]
            if tasks is not None
            else list(range(len(self.tasks)))
        )
        data = []
        for c in idx:
            buf = self.tasks[c].buffer
            assert buf is not None
            data.append(
                (c, tensor(np.array(buf.obs), self.device), tensor(np.array(buf.act), self.device))
            )
        bs = self.config.batch_size
        n_batches = max(int(np.ceil(len(x) / bs)) for _, x, _ in data)
        total_steps, step = epochs * n_batches, 0
        t0 = time.perf_counter()
        for _ in range(epochs):
            perms = [self._rng.permutation(len(x)) for _, x, _ in data]
            sums = {c: 0.0 for c in idx}
            for b in range(n_batches):
                schedule_lr(
                    self.optimizer,
                    self.config.lr,
                    1.0 - step / total_steps,
                    self.config.lr_schedule,
                )
                step += 1
                loss = torch.zeros(())
                for (c, x, a), perm in zip(data, perms, strict=True):
                    j = tensor(perm[(b * bs) % len(perm) :][:bs], self.device)
                    term = self._loss(c, x[j], a[j])
                    sums[c] += float(term.detach()) / n_batches
                    loss = loss + term
                self.optimizer.zero_grad(set_to_none=True)
                loss.backward()
                self.optimizer.step()
            for c in idx:
                self.epochs[c] += 1
            self.losses.append({self.tasks[c].ref.name: v for c, v in sums.items()})
        self.wall_time_s += time.perf_counter() - t0
        return self

    def finetune(self, task: Any, demos: Demonstrations, *, epochs: int) -> BC:
        """Adds `task` and trains on its demonstrations only (sequential fine-tuning)."""
        c = self.add_task(task, demos)
        return self.train(epochs, tasks=[c])

    def loss(self, task: Any = 0) -> float:
        """The BC loss on all of `task`'s demonstrations (no gradient)."""
        c = self.tasks.index(task)
        buf = self.tasks[c].buffer
        assert buf is not None
        with torch.no_grad():
            x, a = tensor(np.array(buf.obs), self.device), tensor(np.array(buf.act), self.device)
            return float(self._loss(c, x, a))

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Writes the model atomically."""
        return write_checkpoint(
            path,
            {
                "format": _FORMAT,
                "format_version": 1,
                "config": self.config.to_dict(),
                "seed": self.seed,
                "tasks": [
                    {"ref": s.ref.to_dict(), "demos": demos_bytes(s.demos)} for s in self.tasks
                ],
                "policy": self.policy.state_dict(),
                "optimizer": self.optimizer.state_dict(),
                "rng": self._rng.bit_generator.state,
                "epochs": list(self.epochs),
                "losses": list(self.losses),
                "wall_time_s": self.wall_time_s,
            },
        )

    @classmethod
    def load(cls, path: str | os.PathLike[str], *, device: str | None = None) -> BC:
        """Restores a model written by `save` (another file raises `ValueError`), on
        `device` if given (else the saved config's)."""
        state = read_checkpoint(path, fmt=_FORMAT, versions=(1,), what="BC")
        keys: dict[str, type | tuple[type, ...]] = {
            "config": dict,
            "seed": int,
            "tasks": list,
            "policy": dict,
            "optimizer": dict,
            "rng": dict,
            "epochs": list,
            "losses": list,
            "wall_time_s": (int, float),
        }
        require_keys(state, keys, path=path, what="BC")
        torch_rng = torch.get_rng_state()
        try:
            with restoring(path, "BC"):
                demos = [
                    demos_from_bytes(
                        t["demos"], source=f"{str(path)!r} (demonstrations of task {i})"
                    )
                    for i, t in enumerate(state["tasks"])
                ]
                config = dict(state["config"])
                if device is not None:
                    config["device"] = device
                model = cls(state["tasks"][0]["ref"], demos[0], config=config, seed=state["seed"])
                for t, d in zip(state["tasks"][1:], demos[1:], strict=True):
                    model.add_task(t["ref"], d)
                model.policy.load_state_dict(state["policy"])
                model.optimizer.load_state_dict(state["optimizer"])
                model._rng.bit_generator.state = state["rng"]
                model.epochs = list(state["epochs"])
                model.losses = list(state["losses"])
                model.wall_time_s = float(state["wall_time_s"])
        except BaseException:
            torch.set_rng_state(torch_rng)  # a failed load leaves no global state behind
            raise
        return model

    def __repr__(self) -> str:
        return f"BC({', '.join(s.ref.name for s in self.tasks)}, epochs={self.epochs})"
