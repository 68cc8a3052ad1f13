"""GAMA-PA: generative adversarial MDP alignment, then zero-shot policy adaptation (Kim, Gu,
Song, Zhao, Ermon, "Domain Adaptive Imitation Learning", ICML 2020) — the chapter-3 baseline
of Table 3.3. Written from the paper and a reading of its TensorFlow 1 code
(ermongroup/dail); nothing is copied.

Two domains: x (the expert domain) and y (the learner domain). An **alignment task set**
(`dtail.baselines.alignment_tasks`): tasks T_1..T_K demonstrated in both domains. GAMA
learns a state map f: S_y → S_x and an action map g: A_x → A_y. With, per alignment task,

- π_x^k: BC on the x demonstrations of task k (one task-conditioned network),
- P_x, P_y: learned one-step dynamics of each domain (on the demonstrations' transitions),
- D_k: a discriminator per task (one network with K output logits),

and a y demonstration transition (s_y, a_y) of task k, the maps are fitted to

    ŝ_x = f(s_y),  â_x = π_x^k(ŝ_x),  â_y = g(â_x),  ŝ'_x = f(P_y(s_y, â_y))
    L(f, g) = bc_weight  · ℓ(â_y, a_y)                             (BC through the maps in y)
            + adv_weight · BCE(D_k(ŝ_x, â_x, ŝ'_x), real)          (adversarial MDP alignment)
            + dyn_weight · ‖P_x(ŝ_x, â_x) − ŝ'_x‖²                 (dynamics consistency)

while D_k separates (s_x, a_x, s'_x) of x's task-k demonstrations from (ŝ_x, â_x, ŝ'_x). The
first two terms and the fake transition through P_y are the paper code's GAMA actor loss
(its ``action_loss`` + ``gen_weight · gen_loss``, ``sas_fake``); the third is the code's
``temporal_loss`` (monitored there), used here as a loss so that the maps respect x's
dynamics. ℓ: squared error of the normalized action (Box), cross-entropy (Discrete).
Discrete actions inside the graph are straight-through one-hot vectors (hard forward, softmax
gradient), so the discriminator never tells demonstrations from soft actions. Not built: the
paper's inverse state map f⁻¹ (an autoencoder term that does not train f in the code) and
the DDPG expert (here every expert-domain policy is BC on demonstrations).

Zero-shot ("PA"): the target task has demonstrations only in x; π_x is BC on them
(`fit_policy`) and the learner-domain policy is π_y(s_y) = g(π_x(f(s_y))) (`predict`): no RL
in y, no y-domain reward.

States are normalized by the alignment demonstrations' statistics of their domain (f maps
normalized y to normalized x); the target policy has its own statistics (its demonstrations
cover other states than the alignment tasks').
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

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
from dtail.agents.core.networks import build_mlp
from dtail.agents.core.tasks import TaskSlot, as_task_ref
from dtail.baselines.alignment_tasks import AlignmentSet, AlignmentTask, alignment_set
from dtail.data import Demonstrations

__all__ = ["GAMAPA", "GAMAConfig", "domain_name", "load_gama_config"]

_FORMAT = "dtail.GAMAPA"


@dataclass
class GAMAConfig(ConfigDict):
    """Hyper-parameters of GAMA-PA (defaults: ``dtail/configs/baseline/gama_pa.yaml``)."""

    _label: ClassVar[str] = "GAMA-PA"

    state_map_hidden: tuple[int, ...] = (64, 64)
    """Hidden layers of f (() : a linear map)."""
    action_map_hidden: tuple[int, ...] = (32,)
    """Hidden layers of g (() : a linear map before the output squashing)."""
    hidden: tuple[int, ...] = (64, 64)
    """Hidden layers of the policies, the dynamics models and the discriminator."""
    map_lr: float = 1e-3
    """Adam learning rate of f and g."""
    model_lr: float = 1e-3
    """Adam learning rate of π_x^k, P_x and P_y."""
    disc_lr: float = 1e-3
    """Adam learning rate of the discriminator."""
    policy_lr: float = 1e-3
    """Adam learning rate of the target task's expert-domain BC policy."""
    batch_size: int = 128
    """Transitions per task and domain per alignment iteration."""
    policy_batch_size: int = 256
    """Demonstration pairs per minibatch of `fit_policy`."""
    bc_weight: float = 1.0
    """Weight of the BC-through-the-maps term in y."""
    adv_weight: float = 0.1
    """Weight of the adversarial term (the paper code: 0.001 of a much larger BC loss)."""
    dyn_weight: float = 1.0
    """Weight of the dynamics-consistency term."""
    disc_updates: int = 1
    """Discriminator steps per alignment iteration (0: the maps fit BC and dynamics only)."""
    residual_maps: bool = False
    """Only for two domains with the same spaces: f and g are the identity (in raw units)
    plus an MLP whose last layer starts at zero, so the maps start at "the domains are the
    same" and learn the difference (not in the paper: its maps are free MLPs)."""
    n_align_demos: int = 10
    """Demonstrations per alignment task and domain when the set is built by name."""
    obs_norm_epsilon: float = 1e-4
    """Added to the state variances before normalizing."""
    obs_clip: float = 10.0
    """Normalized states are clipped to ±obs_clip."""

    def _value_problems(self, skip: set[str]) -> list[str]:
        out = []
        for name in ("state_map_hidden", "action_map_hidden", "hidden"):
            if name not in skip:
                setattr(self, name, tuple(int(v) for v in getattr(self, name)))
                if any(v <= 0 for v in getattr(self, name)):
                    out.append(f"{name} must hold positive ints, got {getattr(self, name)!r}")
        for name in ("batch_size", "policy_batch_size", "n_align_demos"):
            v = getattr(self, name)
            if name not in skip and v <= 0:
                out.append(f"{name} must be a positive int, got {v!r}")
        for name in ("map_lr", "model_lr", "disc_lr", "policy_lr"):
            v = getattr(self, name)
            if name not in skip and not v > 0:
                out.append(f"{name} must be > 0, got {v!r}")
        for name in ("bc_weight", "adv_weight", "dyn_weight", "obs_norm_epsilon", "obs_clip"):
            v = getattr(self, name)
            if name not in skip and not v >= 0:
                out.append(f"{name} must be >= 0, got {v!r}")
        if "disc_updates" not in skip and self.disc_updates < 0:
            out.append(f"disc_updates must be >= 0, got {self.disc_updates!r}")
        return out


def load_gama_config(overrides: Mapping[str, Any] | None = None) -> GAMAConfig:
    """``dtail/configs/baseline/gama_pa.yaml`` with `overrides` over it."""
    from importlib import resources

    import yaml

    text = (resources.files("dtail.configs") / "baseline" / "gama_pa.yaml").read_text()
    data = yaml.safe_load(text) or {}
    return GAMAConfig.from_dict({**data, **dict(overrides or {})})


def domain_name(task: Any) -> str:
    """The domain name of a task: its dtail env name, or for a Gymnasium env its
    ``task_name`` attribute (else its spec id)."""
    if isinstance(task, gym.Env):
        name = getattr(task, "task_name", None)
        if isinstance(name, str) and name:
            return name
    return as_task_ref(task).name


def _hard(logits: torch.Tensor) -> torch.Tensor:
    """Straight-through one-hot: the argmax forward, the softmax's gradient backward."""
    soft = logits.softmax(-1)
    hard = F.one_hot(soft.argmax(-1), soft.shape[-1]).to(soft.dtype)
    return hard + soft - soft.detach()


class _Policy(nn.Module):
    """An MLP policy on states normalized by its own (mean, std) buffers; `act` is the
    action representation (tanh output for Box, straight-through one-hot for Discrete)."""

    def __init__(self, n_in: int, hidden: Sequence[int], n_act: int, discrete: bool) -> None:
        super().__init__()
        self.discrete = discrete
        self.net = build_mlp(n_in, hidden, n_act)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)

    def act(self, x: torch.Tensor) -> torch.Tensor:
        out = self.net(x)
        return _hard(out) if self.discrete else torch.tanh(out)

    def loss(self, x: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        """BC loss against action representations `a` (one-hot or normalized)."""
        out = self.net(x)
        if self.discrete:
            return F.cross_entropy(out, a.argmax(-1))
        return (torch.tanh(out) - a).pow(2).sum(-1).mean()


def _zero_last(net: nn.Module) -> nn.Module:
    last = [m for m in net.modules() if isinstance(m, nn.Linear)][-1]
    nn.init.zeros_(last.weight)
    nn.init.zeros_(last.bias)
    return net


class _ResidualState(nn.Module):
    """f for two domains of one state space: y's normalized state mapped to x's normalization
    unchanged in raw units (``s · σ_y / σ_x + (μ_y − μ_x) / σ_x``), plus an MLP (0 at init)."""

    def __init__(
        self,
        hidden: Sequence[int],
        x_stats: tuple[torch.Tensor, torch.Tensor],
        y_stats: tuple[torch.Tensor, torch.Tensor],
    ) -> None:
        super().__init__()
        self.register_buffer("scale", y_stats[1] / x_stats[1])
        self.register_buffer("shift", (y_stats[0] - x_stats[0]) / x_stats[1])
        self.net = _zero_last(build_mlp(len(x_stats[0]), hidden, len(x_stats[0])))

    def forward(self, s: torch.Tensor) -> torch.Tensor:
        return s * self.scale + self.shift + self.net(s)


class _ResidualAction(nn.Module):
    """g for two domains of one Box action space: the pre-tanh output that reproduces the
    normalized action (atanh, inputs kept inside ±0.995), plus an MLP (0 at init)."""

    def __init__(self, hidden: Sequence[int], n_act: int) -> None:
        super().__init__()
        self.net = _zero_last(build_mlp(n_act, hidden, n_act))

    def forward(self, a: torch.Tensor) -> torch.Tensor:
        return torch.atanh(a.clamp(-0.995, 0.995)) + self.net(a)


@dataclass
class _Data:
    """One task's transitions in one domain: normalized states, action representations."""

    s: torch.Tensor
    a: torch.Tensor
    s2: torch.Tensor


class GAMAPA:
    """GAMA-PA (see the module docstring).

    Args:
        expert_task: the expert domain x: a dtail env name, ``{"name", "physics"}`` or a
            Gymnasium env (its domain name: `domain_name`).
        learner_task: the learner domain y, likewise.
        alignment: the alignment task set: an `AlignmentSet`, a list of pairs (x-domain
            demonstrations, y-domain demonstrations) of the same task, or a pair name
            ``"<expert>-><learner>"`` (e.g. ``"pendulum->cartpole"``) built by
            `dtail.baselines.alignment_tasks.alignment_set`.
        config: `GAMAConfig` or a mapping; None: defaults.
        seed: seeds initialization, minibatches and (for a named set) the demonstrations.

    Raises:
        ValueError: an alignment set of another pair (named, before any work); demonstrations
            that do not fit their domain (empty, wrong shapes, NaN).
    """

    def __init__(
        self,
        expert_task: Any,
        learner_task: Any,
        alignment: AlignmentSet | Sequence[tuple[Demonstrations, Demonstrations]] | str,
        *,
        config: GAMAConfig | Mapping[str, Any] | None = None,
        seed: int = 0,
    ) -> None:
        if isinstance(config, Mapping):
            config = GAMAConfig.from_dict(config)
        self.config = c = config or GAMAConfig()
        self.seed = seed = check_agent_seed(seed)
        self.expert_task, self.learner_task = expert_task, learner_task
        x_name, y_name = domain_name(expert_task), domain_name(learner_task)
        if isinstance(alignment, str):
            self._check_name(alignment, x_name, y_name)  # before any work
            alignment = alignment_set(x_name, y_name, n=c.n_align_demos, seed=seed)
        self.alignment = self._alignment(alignment, x_name, y_name)
        # the spaces of both domains and the demonstrations' checks (named errors)
        self.x_slot = TaskSlot.create(
            0, expert_task, self.alignment.tasks[0].expert_demos, allow_discrete=True
        )
        self.y_slot = TaskSlot.create(
            1, learner_task, self.alignment.tasks[0].learner_demos, allow_discrete=True
        )
        for t in self.alignment.tasks[1:]:
            TaskSlot._check_demos(
                self.x_slot.ref,
                t.expert_demos,
                obs_dim=self.x_slot.obs_dim,
                act_dim=self.x_slot.act_dim,
                discrete=self.x_slot.discrete,
            )
            TaskSlot._check_demos(
                self.y_slot.ref,
                t.learner_demos,
                obs_dim=self.y_slot.obs_dim,
                act_dim=self.y_slot.act_dim,
                discrete=self.y_slot.discrete,
            )
        self.K = len(self.alignment.tasks)
        self._x_stats = self._stats([t.expert_demos for t in self.alignment.tasks])
        self._y_stats = self._stats([t.learner_demos for t in self.alignment.tasks])
        self._x_data = [
            self._transitions(t.expert_demos, self.x_slot, self._x_stats)
            for t in self.alignment.tasks
        ]
        self._y_data = [
            self._transitions(t.learner_demos, self.y_slot, self._y_stats)
            for t in self.alignment.tasks
        ]
        nx, ny = self.x_slot.obs_dim, self.y_slot.obs_dim
        ax, ay = self.x_slot.act_dim, self.y_slot.act_dim
        torch.manual_seed(seed)
        self._rng = np.random.default_rng(seed)
        if c.residual_maps:
            same = (nx, ax, self.x_slot.discrete) == (ny, ay, self.y_slot.discrete)
            if not same or self.y_slot.discrete:
                raise ValueError(
                    f"GAMA-PA: residual_maps needs two domains with the same spaces and Box "
                    f"actions; {x_name} has {nx} observations / {ax} "
                    f"{'discrete' if self.x_slot.discrete else 'Box'} actions, {y_name} {ny} / "
                    f"{ay} {'discrete' if self.y_slot.discrete else 'Box'}"
                )
            self.f: nn.Module = _ResidualState(c.state_map_hidden, self._x_stats, self._y_stats)
            self.g: nn.Module = _ResidualAction(c.action_map_hidden, ay)
        else:
            self.f = build_mlp(ny, c.state_map_hidden, nx)
            self.g = build_mlp(ax, c.action_map_hidden, ay)
        self.pi_align = _Policy(nx + self.K, c.hidden, ax, self.x_slot.discrete)
        self.p_x = build_mlp(nx + ax, c.hidden, nx)
        self.p_y = build_mlp(ny + ay, c.hidden, ny)
        self.disc = build_mlp(2 * nx + ax, c.hidden, self.K)
        self.pi_target = _Policy(nx, c.hidden, ax, self.x_slot.discrete)
        self.target_stats = (torch.zeros(nx), torch.ones(nx))
        self.target_demos: Demonstrations | None = None
        self.opt_maps = torch.optim.Adam([*self.f.parameters(), *self.g.parameters()], c.map_lr)
        self.opt_models = torch.optim.Adam(
            [*self.pi_align.parameters(), *self.p_x.parameters(), *self.p_y.parameters()],
            c.model_lr,
        )
        self.opt_disc = torch.optim.Adam(self.disc.parameters(), c.disc_lr)
        self.opt_policy = torch.optim.Adam(self.pi_target.parameters(), c.policy_lr)
        self.iterations = 0
        """Alignment iterations done."""
        self.policy_epochs = 0
        """BC epochs of the target policy done."""
        self.losses: list[dict[str, float]] = []
        """Per alignment iteration: the terms of the maps' loss, the models' and D's."""
        self.policy_losses: list[float] = []
        self.wall_time_s = 0.0
        """Seconds spent in `fit_alignment` and `fit_policy`."""

    # -- set-up ----------------------------------------------------------------------------

    @staticmethod
    def _check_name(name: str, x_name: str, y_name: str) -> None:
        """A set's name ``"<expert>-><learner>"`` against the pair (named `ValueError`)."""
        expert, sep, learner = name.partition("->")
        if not sep:
            raise ValueError(
                f"an alignment set name is '<expert>-><learner>' (e.g. 'pendulum->cartpole'), "
                f"got {name!r}"
            )
        if (expert.strip(), learner.strip()) != (x_name, y_name):
            raise ValueError(
                f"the alignment task set {name!r} is for {expert.strip()} → {learner.strip()}, "
                f"but this pair is {x_name} → {y_name}"
            )

    @staticmethod
    def _alignment(alignment: Any, x_name: str, y_name: str) -> AlignmentSet:
        if not isinstance(alignment, AlignmentSet):
            if isinstance(alignment, str | bytes) or not isinstance(alignment, Sequence):
                raise TypeError(
                    "alignment must be an AlignmentSet, a list of (x demos, y demos) pairs or "
                    f"a pair name, got {type(alignment).__name__}"
                )
            alignment = AlignmentSet.from_pairs(alignment)
        if (alignment.expert, alignment.learner) != (x_name, y_name):
            raise ValueError(
                f"the alignment task set is for {alignment.expert} → {alignment.learner}, "
                f"but this pair is {x_name} → {y_name}: build one for {x_name} → {y_name}"
            )
        if not alignment.tasks:
            raise ValueError("the alignment task set has no tasks")
        return alignment

    def _stats(self, demos: Sequence[Demonstrations]) -> tuple[torch.Tensor, torch.Tensor]:
        obs = np.concatenate([tr.obs for d in demos for tr in d]).astype(np.float64)
        std = np.sqrt(obs.var(0) + self.config.obs_norm_epsilon)
        return torch.as_tensor(obs.mean(0), dtype=torch.float32), torch.as_tensor(
            std, dtype=torch.float32
        )

    def _norm(self, obs: Any, stats: tuple[torch.Tensor, torch.Tensor]) -> torch.Tensor:
        x = torch.as_tensor(np.asarray(obs, np.float32))
        clip = self.config.obs_clip
        return ((x - stats[0]) / stats[1]).clamp(-clip, clip)

    def _transitions(
        self, demos: Demonstrations, slot: TaskSlot, stats: tuple[torch.Tensor, torch.Tensor]
    ) -> _Data:
        s = np.concatenate([tr.obs[:-1] for tr in demos])
        s2 = np.concatenate([tr.obs[1:] for tr in demos])
        a = np.concatenate([slot.normalize_actions(tr.acts) for tr in demos])
        return _Data(
            self._norm(s, stats), torch.as_tensor(a, dtype=torch.float32), self._norm(s2, stats)
        )

    # -- the maps --------------------------------------------------------------------------

    def _g(self, a_x: torch.Tensor) -> torch.Tensor:
        """g's raw output: logits (Discrete y) or a pre-tanh action (Box y)."""
        return self.g(a_x)

    def _y_act(self, out: torch.Tensor) -> torch.Tensor:
        return _hard(out) if self.y_slot.discrete else torch.tanh(out)

    def _terms(self, k: int, y: _Data) -> dict[str, torch.Tensor]:
        """The maps' loss terms on y transitions of task k (with the graph)."""
        onehot = F.one_hot(torch.full((len(y.s),), k), self.K).float()
        s_x = self.f(y.s)
        a_x = self.pi_align.act(torch.cat([s_x, onehot], -1))
        out = self._g(a_x)
        if self.y_slot.discrete:
            bc = F.cross_entropy(out, y.a.argmax(-1))
        else:
            bc = (torch.tanh(out) - y.a).pow(2).sum(-1).mean()
        a_y = self._y_act(out)
        s2_y = y.s + self.p_y(torch.cat([y.s, a_y], -1))
        s2_x = self.f(s2_y)
        dyn = (s_x + self.p_x(torch.cat([s_x, a_x], -1)) - s2_x).pow(2).sum(-1).mean()
        fake = torch.cat([s_x, a_x, s2_x], -1)
        return {"bc": bc, "dyn": dyn, "fake": fake}

    def _sample(self, data: _Data, n: int) -> _Data:
        j = torch.as_tensor(self._rng.integers(0, len(data.s), size=n))
        return _Data(data.s[j], data.a[j], data.s2[j])

    def fit_alignment(
        self,
        iterations: int,
        *,
        checkpoint_path: str | os.PathLike[str] | None = None,
        checkpoint_every: int = 0,
    ) -> GAMAPA:
        """`iterations` more alignment iterations: per iteration one step of the x policies
        and dynamics models, `disc_updates` of D and one of the maps (every task's minibatch
        in each). With `checkpoint_path`, saved every `checkpoint_every` iterations and at
        the end (a run resumed from it continues bit for bit)."""
        if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 0:
            raise ValueError(f"iterations must be an int >= 0, got {iterations!r}")
        c, bs = self.config, self.config.batch_size
        t0 = time.perf_counter()
        for _ in range(iterations):
            xb = [self._sample(d, bs) for d in self._x_data]
            yb = [self._sample(d, bs) for d in self._y_data]
            # the expert-domain policies of the alignment tasks and both dynamics models
            model = torch.zeros(())
            for k, (x, y) in enumerate(zip(xb, yb, strict=True)):
                onehot = F.one_hot(torch.full((len(x.s),), k), self.K).float()
                model = model + self.pi_align.loss(torch.cat([x.s, onehot], -1), x.a)
                model = (
                    model + (x.s + self.p_x(torch.cat([x.s, x.a], -1)) - x.s2).pow(2).sum(-1).mean()
                )
                model = (
                    model + (y.s + self.p_y(torch.cat([y.s, y.a], -1)) - y.s2).pow(2).sum(-1).mean()
                )
            self.opt_models.zero_grad(set_to_none=True)
            model.backward()
            self.opt_models.step()
            # the discriminators
            disc_loss = 0.0
            for _ in range(c.disc_updates):
                loss = torch.zeros(())
                for k, (x, y) in enumerate(zip(xb, yb, strict=True)):
                    with torch.no_grad():
                        fake = self._terms(k, y)["fake"]
                    real = torch.cat([x.s, x.a, x.s2], -1)
                    lr, lf = self.disc(real)[:, k], self.disc(fake)[:, k]
                    loss = loss + F.binary_cross_entropy_with_logits(lr, torch.ones_like(lr))
                    loss = loss + F.binary_cross_entropy_with_logits(lf, torch.zeros_like(lf))
                self.opt_disc.zero_grad(set_to_none=True)
                loss.backward()
                self.opt_disc.step()
                disc_loss = float(loss.detach()) / self.K
            # the maps
            sums = {"bc": torch.zeros(()), "dyn": torch.zeros(()), "adv": torch.zeros(())}
            for k, y in enumerate(yb):
                t = self._terms(k, y)
                sums["bc"] = sums["bc"] + t["bc"] / self.K
                sums["dyn"] = sums["dyn"] + t["dyn"] / self.K
                if c.disc_updates and c.adv_weight:
                    lf = self.disc(t["fake"])[:, k]
                    sums["adv"] = (
                        sums["adv"]
                        + F.binary_cross_entropy_with_logits(lf, torch.ones_like(lf)) / self.K
                    )
            loss = (
                c.bc_weight * sums["bc"] + c.dyn_weight * sums["dyn"] + c.adv_weight * sums["adv"]
            )
            self.opt_maps.zero_grad(set_to_none=True)
            loss.backward()
            self.opt_maps.step()
            self.iterations += 1
            self.losses.append(
                {
                    **{k: float(v.detach()) for k, v in sums.items()},
                    "model": float(model.detach()) / self.K,
                    "disc": disc_loss,
                }
            )
            if (
                checkpoint_path is not None
                and checkpoint_every
                and (self.iterations % checkpoint_every == 0)
            ):
                self.wall_time_s += time.perf_counter() - t0
                t0 = time.perf_counter()
                self.save(checkpoint_path)
        self.wall_time_s += time.perf_counter() - t0
        if checkpoint_path is not None:
            self.save(checkpoint_path)
        return self

    def alignment_loss(self) -> float:
        """The maps' non-adversarial objective on every y alignment transition (no
        gradient): ``bc_weight · BC-through-the-maps + dyn_weight · dynamics consistency``,
        averaged over the tasks — what fitting the alignment lowers."""
        c = self.config
        total = 0.0
        with torch.no_grad():
            for k, y in enumerate(self._y_data):
                t = self._terms(k, y)
                total += (c.bc_weight * float(t["bc"]) + c.dyn_weight * float(t["dyn"])) / self.K
        return total

    def map_state(self, obs_y: Any) -> np.ndarray:
        """f: learner-domain states → expert-domain states (raw units, no gradient)."""
        with torch.no_grad():
            s = self.f(self._norm(obs_y, self._y_stats))
            return (s * self._x_stats[1] + self._x_stats[0]).numpy()

    def map_action(self, act_x: Any) -> np.ndarray:
        """g: expert-domain env actions → learner-domain env actions (no gradient)."""
        a = torch.as_tensor(self.x_slot.normalize_actions(np.asarray(act_x)), dtype=torch.float32)
        with torch.no_grad():
            out = self._g(a)
            rep = out if self.y_slot.discrete else torch.tanh(out)
        return self.y_slot.env_actions(rep.numpy())

    # -- the target task -------------------------------------------------------------------

    def fit_policy(self, target_demos_x: Demonstrations, epochs: int) -> GAMAPA:
        """BC of the target task's expert-domain policy π_x on `target_demos_x` (the
        expert domain's demonstrations; named `ValueError` for ones that do not fit it)."""
        if isinstance(epochs, bool) or not isinstance(epochs, int) or epochs <= 0:
            raise ValueError(f"epochs must be a positive int, got {epochs!r}")
        if self.target_demos is None:
            TaskSlot._check_demos(
                self.x_slot.ref,
                target_demos_x,
                obs_dim=self.x_slot.obs_dim,
                act_dim=self.x_slot.act_dim,
                discrete=self.x_slot.discrete,
            )
            self.target_demos = target_demos_x
            self.target_stats = self._stats([target_demos_x])
        elif target_demos_x is not self.target_demos:
            raise ValueError("fit_policy continues on the demonstrations it was first given")
        s = self._norm(np.concatenate([tr.obs[:-1] for tr in self.target_demos]), self.target_stats)
        a = torch.as_tensor(
            np.concatenate([self.x_slot.normalize_actions(tr.acts) for tr in self.target_demos]),
            dtype=torch.float32,
        )
        bs = self.config.policy_batch_size
        t0 = time.perf_counter()
        for _ in range(epochs):
            perm = torch.as_tensor(self._rng.permutation(len(s)))
            total = 0.0
            for b in range(0, len(s), bs):
                j = perm[b : b + bs]
                loss = self.pi_target.loss(s[j], a[j])
                self.opt_policy.zero_grad(set_to_none=True)
                loss.backward()
                self.opt_policy.step()
                total += float(loss.detach()) * len(j) / len(s)
            self.policy_epochs += 1
            self.policy_losses.append(total)
        self.wall_time_s += time.perf_counter() - t0
        return self

    def predict(self, obs: Any, deterministic: bool = True, **_: Any) -> tuple[Any, None]:
        """π_y(s_y) = g(π_x(f(s_y))) in the learner domain's action space (Discrete: the
        argmax of g's logits). One observation or a batch. Deterministic always."""
        if self.target_demos is None:
            raise RuntimeError("GAMAPA.predict needs the target policy: call fit_policy first")
        obs = np.asarray(obs, np.float32)
        single = obs.ndim == 1
        with torch.no_grad():
            s_x = self.f(self._norm(obs.reshape(-1, self.y_slot.obs_dim), self._y_stats))
            raw = s_x * self._x_stats[1] + self._x_stats[0]
            a_x = self.pi_target.act(
                ((raw - self.target_stats[0]) / self.target_stats[1]).clamp(
                    -self.config.obs_clip, self.config.obs_clip
                )
            )
            out = self._g(a_x)
            rep = out if self.y_slot.discrete else torch.tanh(out)
        act = self.y_slot.env_actions(rep.numpy())
        return (act[0] if single else act), None

    # -- checkpoints -----------------------------------------------------------------------

    _MODULES = ("f", "g", "pi_align", "p_x", "p_y", "disc", "pi_target")
    _OPTIMIZERS = ("opt_maps", "opt_models", "opt_disc", "opt_policy")

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Writes the model atomically (the safe checkpoint container, type tag
        ``dtail.GAMAPA``)."""
        return write_checkpoint(
            path,
            {
                "format": _FORMAT,
                "format_version": 1,
                "config": self.config.to_dict(),
                "seed": self.seed,
                "expert_task": as_task_ref(self.expert_task).to_dict(),
                "learner_task": as_task_ref(self.learner_task).to_dict(),
                "alignment": {
                    "expert": self.alignment.expert,
                    "learner": self.alignment.learner,
                    "tasks": [
                        {
                            "name": t.name,
                            "x": demos_bytes(t.expert_demos),
                            "y": demos_bytes(t.learner_demos),
                        }
                        for t in self.alignment.tasks
                    ],
                },
                "target_demos": None
                if self.target_demos is None
                else demos_bytes(self.target_demos),
                "target_stats": [t.clone() for t in self.target_stats],
                "modules": {m: getattr(self, m).state_dict() for m in self._MODULES},
                "optimizers": {o: getattr(self, o).state_dict() for o in self._OPTIMIZERS},
                "rng": self._rng.bit_generator.state,
                "iterations": self.iterations,
                "policy_epochs": self.policy_epochs,
                "losses": list(self.losses),
                "policy_losses": list(self.policy_losses),
                "wall_time_s": self.wall_time_s,
            },
        )

    @classmethod
    def load(
        cls,
        path: str | os.PathLike[str],
        *,
        expert_task: Any = None,
        learner_task: Any = None,
    ) -> GAMAPA:
        """Restores a model written by `save` (another file, e.g. another baseline's
        checkpoint, raises a `ValueError` naming it). `expert_task` / `learner_task`: the
        domains when they were Gymnasium envs (the checkpoint holds their names only)."""
        state = read_checkpoint(path, fmt=_FORMAT, versions=(1,), what="GAMA-PA")
        keys: dict[str, type | tuple[type, ...]] = {
            "config": dict,
            "seed": int,
            "expert_task": dict,
            "learner_task": dict,
            "alignment": dict,
            "target_stats": list,
            "modules": dict,
            "optimizers": dict,
            "rng": dict,
            "iterations": int,
            "policy_epochs": int,
            "losses": list,
            "policy_losses": list,
            "wall_time_s": (int, float),
        }
        require_keys(state, keys, path=path, what="GAMA-PA")
        torch_rng = torch.get_rng_state()
        try:
            with restoring(path, "GAMA-PA"):
                al = state["alignment"]
                src = f"{str(path)!r} (alignment demonstrations)"
                aset = AlignmentSet(
                    str(al["expert"]),
                    str(al["learner"]),
                    tuple(
                        AlignmentTask(
                            str(t["name"]),
                            demos_from_bytes(t["x"], source=src),
                            demos_from_bytes(t["y"], source=src),
                        )
                        for t in al["tasks"]
                    ),
                )
                model = cls(
                    expert_task if expert_task is not None else state["expert_task"],
                    learner_task if learner_task is not None else state["learner_task"],
                    aset,
                    config=state["config"],
                    seed=state["seed"],
                )
                for m in cls._MODULES:
                    getattr(model, m).load_state_dict(state["modules"][m])
                for o in cls._OPTIMIZERS:
                    getattr(model, o).load_state_dict(state["optimizers"][o])
                if state.get("target_demos") is not None:
                    model.target_demos = demos_from_bytes(
                        state["target_demos"], source=f"{str(path)!r} (target demonstrations)"
                    )
                model.target_stats = (state["target_stats"][0], state["target_stats"][1])
                model._rng.bit_generator.state = state["rng"]
                model.iterations = int(state["iterations"])
                model.policy_epochs = int(state["policy_epochs"])
                model.losses = list(state["losses"])
                model.policy_losses = list(state["policy_losses"])
                model.wall_time_s = float(state["wall_time_s"])
        except BaseException:
            torch.set_rng_state(torch_rng)  # a failed load leaves no global state behind
            raise
        return model

    def __repr__(self) -> str:
        return (
            f"GAMAPA({self.alignment.expert} → {self.alignment.learner}, "
            f"{self.K} alignment tasks, iterations={self.iterations}, "
            f"policy_epochs={self.policy_epochs})"
        )
