"""DTAIL-GAN: a task embedding, an adversarial imitation learner, and repetition-based
adaptation that reviews the source task while it learns the target task (DESIGN.md §4.1).

On the adversarial core (`dtail.agents.core`), DTAIL-GAN adds:
- the task embedding E: s → z ∈ R^64 read as such: contrastive positives (E(ŝ), sg E(ŝ + ε))
  and, while adapting, negatives (E(ŝ_c), sg E(ŝ_other)) against the other task's demo
  states; the generator's adversarial loss BCE(ℓ(ŝ, G(E(ŝ))), 1) and an optional BC term —
  step 6 of the core's iteration (`_auxiliary_update`);
- optional one generator G per task on the shared E (`task_heads`);
- `adapt`: from the source-trained agent, a repetition schedule decides at every
  iteration whether to review the source task or learn the target task; called again and
  again (tasks 2, 3, …) it adds one task per call and a review selector
  (`dtail.adaptation.continual`) picks which earlier task to review (continual adaptation,
  docs/continual.md);
- optional distillation toward the actor frozen when adaptation began (`distill_weight`).
"""

from __future__ import annotations

import copy
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import torch
from torch import nn

from dtail import losses
from dtail.adaptation.continual import ReviewSelector, UniformReview, adapt_phase, probe_errors
from dtail.adaptation.schedules import Schedule
from dtail.agents.core import AdversarialAgent, AdversarialConfig, TaskSlot, as_task_ref
from dtail.agents.core.base import Phase
from dtail.agents.core.device import tensor
from dtail.agents.core.learners import adam
from dtail.agents.core.policy import state_copy
from dtail.data import Demonstrations
from dtail.features import mlp_forward

__all__ = ["DTAILGAN", "DTAILGANConfig", "adapt_phase"]


@dataclass
class DTAILGANConfig(AdversarialConfig):
    """Hyper-parameters of DTAIL-GAN: the core's (`AdversarialConfig`) and the fields below.
    Defaults: DESIGN.md §4.1 where the thesis fixes them; `agent=dtail_gan_thesis` is the
    thesis's settings, `agent=dtail_gan` ours."""

    adapt_disc_lr: float | None = None
    """The discriminators' learning rate during adaptation (None: disc_lr). The target's D
    starts from scratch with fewer iterations than the source's had."""
    contrastive_weight: float = 0.05
    """Weight of the contrastive loss."""
    sigma_aug: float = 0.1
    """Std of the positive pairs' state noise ε (thesis: 1 in raw units; measured harmful
    here, see docs/results.md)."""
    sigma_aug_in_demo_std: bool = True
    """Measure sigma_aug in units of the demonstrations' per-dimension std (else raw units)."""
    gen_adv_weight: float = 0.0
    """Weight of the generator's adversarial loss BCE(ℓ(ŝ, G(E(ŝ))), 1) (off by default:
    every weight tried stopped learning, see docs/results.md)."""
    bc_weight: float = 0.0
    """Weight of an optional behaviour-cloning loss on demo pairs in the auxiliary step."""
    distill_weight: float = 0.0
    """Source retention during adaptation: weight of a distillation term added to every PPO
    minibatch loss and every auxiliary minibatch of the adaptation phase (target iterations
    and reviews alike), w · mean ‖G(E(x)) − G₀(E₀(x))‖² where E₀, G₀ are the actor frozen
    when adaptation began and x are source states — the demonstration states and the agent's
    own last source rollouts — with the contrastive positives' noise σ_aug added (0: off,
    the thesis' algorithm)."""
    distill_batch_size: int = 256
    """Source states per PPO minibatch for the distillation term."""
    task_heads: bool = False
    """One generator G per task (a new task's G starts as a copy of the latest task's) on
    the shared embedding E, instead of one G for all tasks (the thesis)."""
    aux_steps: int = 4
    """Minibatches of the auxiliary step (contrastive / generator / BC) per iteration."""
    aux_batch_size: int = 256
    """Demo states per minibatch of the auxiliary step."""

    _label: ClassVar[str] = "DTAIL-GAN"
    _positive_ints: ClassVar[tuple[str, ...]] = (
        *AdversarialConfig._positive_ints,
        "aux_batch_size",
        "distill_batch_size",
    )
    _nonnegative_ints: ClassVar[tuple[str, ...]] = (
        *AdversarialConfig._nonnegative_ints,
        "aux_steps",
    )
    _positive: ClassVar[tuple[str, ...]] = (*AdversarialConfig._positive, "adapt_disc_lr")
    _nonnegative: ClassVar[tuple[str, ...]] = (
        *AdversarialConfig._nonnegative,
        "contrastive_weight",
        "sigma_aug",
        "gen_adv_weight",
        "bc_weight",
        "distill_weight",
    )

    def _value_problems(self, skip: set[str]) -> list[str]:
        problems = super()._value_problems(skip)
        if not skip & {"learner", "ppo_bc_weight", "distill_weight"} and (
            self.learner == "trpo" and (self.ppo_bc_weight > 0 or self.distill_weight > 0)
        ):
            problems.append(
                "ppo_bc_weight and distill_weight are terms of the PPO loss; "
                "set them to 0 with learner='trpo'"
            )
        return problems


class DTAILGAN(AdversarialAgent):
    """DTAIL-GAN agent (see the module docstring; the arguments are the core's).

    Args:
        source_task: a dtail env name, ``{"name": ..., "physics": {...}}`` or a Gymnasium env
            (Box actions, bounded).
        source_demos: expert demonstrations of the source task.
        config: `DTAILGANConfig` or a mapping; None: the defaults.
        seed: seeds network initialization, action noise, sampling and env resets.
        tensorboard_log: folder for TensorBoard scalars (None: no logging).
        verbose: 0 silent, 1 progress bar.
    """

    config_class = DTAILGANConfig
    name = "DTAIL-GAN"
    checkpoint_format = "dtail.DTAILGAN"
    allow_discrete = False
    config: DTAILGANConfig

    def __init__(
        self,
        source_task: Any,
        source_demos: Demonstrations,
        *,
        config: DTAILGANConfig | Mapping[str, Any] | None = None,
        seed: int,
        tensorboard_log: str | os.PathLike[str] | None = None,
        verbose: int = 1,
    ) -> None:
        super().__init__(
            source_task,
            source_demos,
            config=config,
            seed=seed,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
        )
        self.schedule_state: dict[str, Any] | None = None
        # the final schedule state of each finished adaptation phase
        self.schedule_history: dict[str, dict[str, Any]] = {}
        # distillation: source states and the actor frozen when adaptation began
        self.anchor: dict[str, Any] | None = None
        # built from `anchor` on first use: per earlier task, the frozen actor and the noise
        # scale
        self._teacher: list[tuple[nn.Sequential, np.ndarray]] | None = None

    # -- the networks, by their DTAIL names ------------------------------------------------

    @property
    def target(self) -> TaskSlot | None:
        """The first target task's slot (after `adapt`)."""
        return self.tasks[1] if len(self.tasks) > 1 else None

    @property
    def latest(self) -> TaskSlot:
        """The task added last (the one the current adaptation learns)."""
        return self.tasks[len(self.tasks) - 1]

    def reviews_per_phase(self) -> dict[str, list[int]]:
        """Per adaptation phase, the iterations spent reviewing each earlier task (the
        phase's last task is the one it learned and is left out)."""
        out = {}
        for k in range(1, len(self.tasks)):
            p = self.counters.phases.get(adapt_phase(k))
            if p is not None:
                out[adapt_phase(k)] = list(p.task_iterations[:k])
        return out

    @property
    def embedding(self) -> nn.Sequential:
        """The task embedding E."""
        return self.policy.embedding

    @property
    def generators(self) -> nn.ModuleList:
        return self.policy.generators

    @property
    def generator(self) -> nn.Sequential:
        """The source task's generator G (the only one without `task_heads`)."""
        return self.policy.generators[0]

    @property
    def log_std(self) -> nn.Parameter:
        """log σ per task, `(n_tasks, max_act)`."""
        return self.policy.log_std

    @property
    def critic(self) -> nn.Sequential:
        return self.policy.critic

    def head(self, c: int) -> nn.Sequential:
        """Task c's generator: its own with `task_heads`, else the shared one."""
        return self.policy.head(c)

    def embed(self, observation: Any, *, task: Any = 0) -> np.ndarray:
        """Task embeddings z = E(s) of native observations of `task`."""
        c = self._task_index(task)
        obs = np.asarray(observation, np.float32).reshape(-1, self.tasks[c].obs_dim)
        return mlp_forward(self._encode(obs, c), self.embedding)

    def _build_optimizers(self) -> None:
        super()._build_optimizers()
        self.aux_optimizer = adam(
            [*self.embedding.parameters(), *self.generators.parameters()], lr=self.config.lr
        )

    @staticmethod
    def _adapting(phase: str) -> bool:
        """Whether `phase` is an adaptation phase ("adapt", "adapt2", …)."""
        return phase.startswith("adapt")

    def _optimizers(self, phase: str) -> list[tuple[torch.optim.Optimizer, float]]:
        cfg = self.config
        disc_lr = cfg.adapt_disc_lr if self._adapting(phase) and cfg.adapt_disc_lr else cfg.disc_lr
        return [
            (self.policy_optimizer, cfg.lr),
            (self.aux_optimizer, cfg.lr),
            *((o, disc_lr) for o in self.discriminators.optimizers),
        ]

    def _aug_scale(self, s: TaskSlot) -> np.ndarray:
        """Std of ε per network-input dimension (normalized units; 0 on padding)."""
        assert s.obs_rms is not None
        std = np.sqrt(s.obs_rms.var[: s.obs_dim] + self.config.obs_norm_epsilon)
        scale = np.zeros(self.max_obs, np.float32)
        scale[: s.obs_dim] = (
            self.config.sigma_aug
            if self.config.sigma_aug_in_demo_std
            else self.config.sigma_aug / std
        )
        return scale

    # -- what DTAIL-GAN adds to the iteration ---------------------------------------------

    def _extra_policy_loss(self, c: int, phase: str) -> Callable[[], torch.Tensor] | None:
        """Distillation while adapting, then the core's BC anchor."""
        distill = self._adapting(phase) and self.anchor is not None
        bc = super()._extra_policy_loss(c, phase)
        if not distill:
            return bc
        return lambda: self._distill_loss() + (bc() if bc is not None else 0.0)

    def _distill_loss(self) -> torch.Tensor:
        """The distillation term on a minibatch of earlier tasks' states (see
        `distill_weight`): with one earlier task (the two-task protocol) the source's states
        alone; with several, an equal share of the minibatch per earlier task, each held to
        its own frozen head, and the mean of their terms."""
        assert self.anchor is not None
        cfg = self.config
        entries = self._anchor_entries()
        if self._teacher is None:
            self._teacher = []
            for j, _, generator in entries:
                e0, g0 = copy.deepcopy(self.embedding), copy.deepcopy(self.head(j))
                e0.load_state_dict(self.anchor["embedding"])
                g0.load_state_dict(generator)
                self._teacher.append(
                    (
                        nn.Sequential(e0, g0).requires_grad_(False),
                        self._aug_scale(self.tasks[j])[: self.tasks[j].obs_dim],
                    )
                )
        n = len(entries)
        size = cfg.distill_batch_size if n == 1 else max(1, cfg.distill_batch_size // n)
        terms = []
        for (j, pool, _), (teacher, scale) in zip(entries, self._teacher, strict=True):
            d = self.tasks[j].obs_dim
            x = pool[self._rng.integers(0, len(pool), size)]
            x[:, :d] += self._rng.standard_normal((len(x), d)).astype(np.float32) * scale
            xt = tensor(x, self.device)
            with torch.no_grad():
                a0 = teacher(xt)
            mean = self.head(j)(self.embedding(xt))
            mask = self.tasks.masks[j].to(mean.device)
            terms.append(((mean - a0).pow(2) * mask).sum(1).mean())
        term = terms[0] if n == 1 else torch.stack(terms).mean()
        return cfg.distill_weight * term

    def _anchor_entries(self) -> list[tuple[int, np.ndarray, dict[str, torch.Tensor]]]:
        """(task, states, frozen head) per earlier task of the anchor: the source's under
        the anchor's "obs" / "generator" keys (the two-task layout), later ones in "more"."""
        assert self.anchor is not None
        return [
            (0, self.anchor["obs"], self.anchor["generator"]),
            *((int(m["task"]), m["obs"], m["generator"]) for m in self.anchor.get("more", [])),
        ]

    def _earlier_states(self, k: int) -> list[np.ndarray]:
        """Per earlier task j < k, the agent's own last rollouts' states (for the anchor),
        read before task k is added."""
        out = []
        for j in range(k):
            own = self._replays.get(j)
            out.append(
                np.array(own.obs, dtype=np.float32)
                if own is not None
                else np.zeros((0, self.max_obs), np.float32)
            )
        return out

    def _make_anchor(self, own_states: np.ndarray | list[np.ndarray]) -> None:
        """Freezes the actor and collects the distillation states (demos + own rollouts) of
        every earlier task (all tasks but the one just added)."""
        per_task = [own_states] if isinstance(own_states, np.ndarray) else list(own_states)
        pools = []
        for j, states in enumerate(per_task):
            demo = self.tasks[j].buffer
            assert demo is not None
            own = np.zeros((len(states), self.max_obs), np.float32)
            own[:, : states.shape[1]] = states  # inputs grow at the end when padding
            pools.append(np.concatenate([np.array(demo.obs, dtype=np.float32), own]))
        self.anchor = {
            "obs": pools[0],
            "embedding": state_copy(self.embedding),
            "generator": state_copy(self.head(0)),
        }
        if len(pools) > 1:
            self.anchor["more"] = [
                {"task": j, "obs": pools[j], "generator": state_copy(self.head(j))}
                for j in range(1, len(pools))
            ]
        self._teacher = None

    def _auxiliary_update(self, c: int, phase: str) -> dict[str, float]:
        """Contrastive loss, the generator's adversarial loss, optional BC (and
        distillation while adapting) on minibatches of task c's demonstration states."""
        cfg = self.config
        adapting = self._adapting(phase)
        distill = adapting and self.anchor is not None
        if cfg.aux_steps == 0 or (
            cfg.contrastive_weight == 0
            and cfg.gen_adv_weight == 0
            and cfg.bc_weight == 0
            and not distill
        ):
            return {}
        slot = self.tasks[c]
        assert slot.buffer is not None
        others = [s for s in self.tasks if s.index != c] if adapting else []
        scale = self._aug_scale(slot)
        disc = self.discriminators[c]
        totals = {"aux/contrastive": 0.0, "aux/generator_adv": 0.0, "aux/bc": 0.0}
        for _ in range(cfg.aux_steps):
            d = slot.buffer.sample(cfg.aux_batch_size)
            x = tensor(d.obs, self.device)
            z = self.embedding(x)
            loss = torch.zeros(())
            if cfg.contrastive_weight > 0:
                eps = self._rng.standard_normal(d.obs.shape).astype(np.float32) * scale
                with torch.no_grad():
                    z_pos = self.embedding(tensor(d.obs + eps, self.device))
                con = losses.contrastive_cosine(z, z_pos, torch.ones(len(z), dtype=torch.bool))
                for o in others:
                    assert o.buffer is not None
                    with torch.no_grad():
                        z_neg = self.embedding(
                            tensor(o.buffer.sample(cfg.aux_batch_size).obs, self.device)
                        )
                    con = con + losses.contrastive_cosine(
                        z, z_neg, torch.zeros(len(z), dtype=torch.bool)
                    )
                loss = loss + cfg.contrastive_weight * con
                totals["aux/contrastive"] += float(con.detach()) / cfg.aux_steps
            a_gen = self.head(c)(z)
            if cfg.gen_adv_weight > 0:
                logits = disc(self.discriminators.torch_inputs(x, a_gen, c)).reshape(-1)
                gen = losses.bce_with_logits(logits, torch.ones_like(logits))
                loss = loss + cfg.gen_adv_weight * gen
                totals["aux/generator_adv"] += float(gen.detach()) / cfg.aux_steps
            if cfg.bc_weight > 0:
                bc = self._bc_term(a_gen, d.act, c)
                loss = loss + cfg.bc_weight * bc
                totals["aux/bc"] += float(bc.detach()) / cfg.aux_steps
            if distill:  # the embedding moves here too: hold the source actions as well
                dl = self._distill_loss()
                loss = loss + dl
                totals["aux/distill"] = (
                    totals.get("aux/distill", 0.0) + float(dl.detach()) / cfg.aux_steps
                )
            self.aux_optimizer.zero_grad(set_to_none=True)
            loss.backward()
            nn.utils.clip_grad_norm_(
                [*self.embedding.parameters(), *self.generators.parameters()], cfg.max_grad_norm
            )
            self.aux_optimizer.step()
            for p in disc.parameters():  # D is not trained by the generator's loss
                p.grad = None
        return totals

    # -- training loops -------------------------------------------------------------------

    def train(
        self,
        total_timesteps: int,
        *,
        checkpoint_path: str | os.PathLike[str] | None = None,
        checkpoint_every: int = 10,
        callback: Callable[[DTAILGAN, dict[str, float]], bool | None] | None = None,
    ) -> DTAILGAN:
        """Trains on the source task until its phase has `total_timesteps` env steps (a
        resumed agent continues where it stopped).

        Args:
            total_timesteps: env steps of the source phase in total.
            checkpoint_path: save a checkpoint there every `checkpoint_every` iterations and at
                the end (atomically).
            callback: called after every iteration with the agent and its stats; returning
                False stops training.
        """
        self._check_steps(total_timesteps, checkpoint_every)
        if self.target is not None:
            raise RuntimeError(
                "train() is the source phase; this agent is already adapting (use adapt())"
            )
        return self._loop(
            "source", total_timesteps, lambda: 0, checkpoint_path, checkpoint_every, callback
        )

    def adapt(
        self,
        target_task: Any,
        target_demos: Demonstrations,
        *,
        schedule: Schedule | ReviewSelector,
        total_timesteps: int,
        checkpoint_path: str | os.PathLike[str] | None = None,
        checkpoint_every: int = 10,
        callback: Callable[[DTAILGAN, dict[str, float]], bool | None] | None = None,
    ) -> DTAILGAN:
        """Adapts to `target_task` from the agent trained so far: at every iteration the
        `schedule` decides whether to review an earlier task or learn the target task, until
        the adaptation phase has `total_timesteps` env steps (reviews included).

        Called again with a new task (tasks 2, 3, …), it adds that task and learns it in a
        phase of its own (`adapt_phase(k)`: "adapt", "adapt2", …), reviewing the earlier
        tasks 0..k−1. `schedule` is either a two-task `Schedule` (``step() → bool``: review
        or not; with several earlier tasks the reviewed one is drawn uniformly, seeded from
        the agent's seed and k) or a `dtail.adaptation.continual.ReviewSelector`, which
        names the earlier task to review (e.g. `LowestRetention`, by the estimated
        retention of each earlier task; no reward, no env step).

        Calling it with the task added last continues that phase (e.g. a resumed agent
        loaded from an adaptation checkpoint); the schedule given must then be of the kind
        it was checkpointed with, and its saved state is restored into it. A task learned
        in an earlier phase, or the source, raises `ValueError`.
        """
        self._check_steps(total_timesteps, checkpoint_every)
        if not isinstance(schedule, Schedule | ReviewSelector):
            raise TypeError(
                "schedule must be a dtail schedule or review selector, "
                f"got {type(schedule).__name__}"
            )
        ref = as_task_ref(target_task)
        known = [s.index for s in self.tasks if s.ref == ref]
        if known and known[0] == 0:
            raise ValueError("the target task is the source task")
        if known and known[0] != len(self.tasks) - 1:
            raise ValueError(
                f"task {ref.name!r} was learned in an earlier phase; this agent now adapts to "
                f"{self.latest.ref.name!r} (adapt() continues the task added last or adds a "
                "new one)"
            )
        if not known:
            k = len(self.tasks)
            if k > 1:
                prev = self.counters.phases.get(adapt_phase(k - 1))
                if prev is None or prev.env_steps == 0:
                    raise ValueError(
                        f"task {self.latest.ref.name!r} has not been learned yet (its phase has "
                        f"no env steps); finish adapt() on it before adding {ref.name!r}"
                    )
            distill = self.config.distill_weight > 0
            own_states = self._earlier_states(k) if distill else []  # their last rollouts
            self._add_task(ref, target_demos)
            if distill:
                self._make_anchor(own_states)
        k = len(self.tasks) - 1
        self.counters.phases.setdefault(adapt_phase(k), Phase(task_iterations=[0] * (k + 1)))
        selector: Schedule | ReviewSelector = schedule
        if k > 1 and isinstance(schedule, Schedule):
            selector = UniformReview(schedule, seed=(self.seed * 7919 + k) % 2**32)
        if self.schedule_state is not None:
            selector.load_state_dict(self.schedule_state)
        elif k > 1:  # a new phase: a selector may start from what the last one learned
            inherit = getattr(selector, "inherit", None)
            previous = self.schedule_history.get(adapt_phase(k - 1))
            if callable(inherit) and previous is not None:
                inherit(previous)

        def pick() -> int:
            if isinstance(selector, Schedule):  # the two-task protocol
                review = selector.step()
                self.schedule_state = selector.state_dict()
                return 0 if review else 1
            j = selector.choose(k, lambda: self.demo_errors(k))
            self.schedule_state = selector.state_dict()
            return k if j is None else j

        return self._loop(
            adapt_phase(k), total_timesteps, pick, checkpoint_path, checkpoint_every, callback
        )

    def _add_task(self, task: Any, demos: Demonstrations) -> TaskSlot:
        """The core's `_add_task`; the schedule state belongs to the previous phase, so a
        new task's phase starts its schedule afresh."""
        latest = len(self.tasks) - 1
        if latest >= 1 and self.schedule_state is not None:  # kept for the next selector
            self.schedule_history[adapt_phase(latest)] = self.schedule_state
        slot = super()._add_task(task, demos)
        self.schedule_state = None
        return slot

    def demo_errors(self, n: int | None = None) -> np.ndarray:
        """`dtail.adaptation.continual.probe_errors` of the first `n` tasks (default: all)."""
        return probe_errors(self, len(self.tasks) if n is None else n)

    # -- checkpoints ----------------------------------------------------------------------

    def _extra_state(self) -> dict[str, Any]:
        return {
            "aux_optimizer": self.aux_optimizer.state_dict(),
            "schedule_state": self.schedule_state,
            "schedule_history": self.schedule_history,
            "anchor": self.anchor,
        }

    def _load_extra_state(self, state: Mapping[str, Any]) -> None:
        self.aux_optimizer.load_state_dict(state["aux_optimizer"])
        self.schedule_state = state["schedule_state"]
        self.schedule_history = dict(state.get("schedule_history") or {})
        self.anchor = state.get("anchor")
