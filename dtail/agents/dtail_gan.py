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
  docs/continual.md). The bookkeeping (phases, selectors, resuming) is the core's
  `ContinualAgent`; DTAIL-GAN's own choices in it are the contrastive negatives against
  the other tasks, the discriminators' learning rate (`adapt_disc_lr`) and
- optional distillation toward the actor frozen when adaptation began (`distill_weight`,
  on the core's anchor of the earlier tasks).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import torch
from torch import nn

from dtail import losses
from dtail.adaptation.continual import adapt_phase
from dtail.agents.core import AdversarialConfig, TaskSlot
from dtail.agents.core.continual import ContinualAgent
from dtail.agents.core.device import tensor
from dtail.agents.core.learners import adam
from dtail.agents.core.rollout import Rollout
from dtail.agents.core.trust_region import PolicyTrustRegion, earlier_tasks_kl, spaced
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
    adapt_trpo_bc_weight: float | None = None
    """TRPO's demonstration term (`trpo_bc_weight`) on the new task's own iterations while
    adapting (None: trpo_bc_weight). The reviews of earlier tasks keep `trpo_bc_weight`, so
    with 0 here their demonstrations hold them while the new task learns from its learned
    reward alone (a term that also holds the new task near BC slows it, docs/results.md)."""
    adapt_log_std_init: float | None = None
    """Initial log σ of each task `adapt` adds (None: log_std_init), so the source can start
    narrow around a BC fit while a new task explores from a wider σ."""
    trpo_rehearsal_weight: float = 0.0
    """With `learner: trpo`, while adapting: w · the mean over earlier tasks of their
    demonstration terms (`trpo_bc_form`, as `trpo_bc_weight`'s; not scheduled) added to the
    new task's TRPO surrogate, so its steps also hold the earlier tasks' policies on their
    demonstrations (0: off; at 1 it held a door worse than the bound alone, docs/results.md
    "Session 35")."""
    trpo_retention_weight: float = 0.0
    """With `learner: trpo`, while adapting: the new task's TRPO step is bounded by its
    rollout's KL + w · the mean over earlier tasks of their policies' KL on their
    demonstration states (up to 1024 evenly spaced), in the Fisher of its direction and in
    its line search, so it avoids directions that move the earlier tasks' actions (0: off,
    the thesis)."""
    adapt_embedding_warmup: int = 0
    """With `learner: trpo`, while adapting: for the phase's first N env steps the new task's
    TRPO steps move only its own G and log σ, not E (as LP-FT's linear probe); reviews move E
    as before (0: off; in its one screen the door held while E did, but the hammer never
    started, docs/results.md "Session 36")."""
    contrastive_weight: float = 0.05
    """Weight of the contrastive loss (0: no contrastive step). The auxiliary step's Adam
    makes its size independent of this weight whenever the loss is the step's only term
    (the source phase by default): there it only switches the step on; while adapting it
    sets the balance against distillation (docs/agents.md)."""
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
    adapt_fresh_head: bool = False
    """With `task_heads`: each task `adapt` adds gets a newly initialized G (small initial
    actions, as the source's G at construction) instead of a copy of the latest task's, so
    a new task does not start from an earlier task's actions (a BC fit's, say)."""
    aux_steps: int = 4
    """Minibatches of the auxiliary step (contrastive / generator / BC) per iteration."""
    aux_batch_size: int = 256
    """Demo states per minibatch of the auxiliary step."""
    aux_max_kl: float | None = None
    """Trust region of the auxiliary step, as TRPO's line search: when its minibatches have
    moved task c's policy by a mean KL above this on the iteration's rollout states or on
    the task's demonstration states (up to 1024 evenly spaced of each), the step is scaled
    back toward the parameters before it (halved up to 10 times, else undone); scaled by
    `lr_schedule` as `trpo_max_kl` is.
    None: unbounded (the thesis's algorithm). Both KLs are logged either way
    (`aux/kl_rollout`, `aux/kl_demos`)."""

    _label: ClassVar[str] = "DTAIL-GAN"
    _positive_ints: ClassVar[tuple[str, ...]] = (
        *AdversarialConfig._positive_ints,
        "aux_batch_size",
        "distill_batch_size",
    )
    _nonnegative_ints: ClassVar[tuple[str, ...]] = (
        *AdversarialConfig._nonnegative_ints,
        "aux_steps",
        "adapt_embedding_warmup",
    )
    _positive: ClassVar[tuple[str, ...]] = (
        *AdversarialConfig._positive,
        "adapt_disc_lr",
        "aux_max_kl",
    )
    _nonnegative: ClassVar[tuple[str, ...]] = (
        *AdversarialConfig._nonnegative,
        "contrastive_weight",
        "sigma_aug",
        "gen_adv_weight",
        "bc_weight",
        "distill_weight",
        "adapt_trpo_bc_weight",
        "trpo_retention_weight",
        "trpo_rehearsal_weight",
    )
    _ppo_loss_terms: ClassVar[tuple[str, ...]] = ("ppo_bc_weight", "distill_weight")
    _trpo_surrogate_terms: ClassVar[tuple[str, ...]] = (
        "trpo_bc_weight",
        "adapt_trpo_bc_weight",
        "trpo_rehearsal_weight",
    )

    def _value_problems(self, skip: set[str]) -> list[str]:
        problems = super()._value_problems(skip)
        if (
            not skip & {"disc_input", "gen_adv_weight"}
            and self.disc_input == "state"
            and self.gen_adv_weight > 0
        ):
            problems.append(
                "gen_adv_weight > 0 trains G through D, which a state-only D "
                "(disc_input 'state') does not let reach the actions: set it to 0"
            )
        if not skip & {"task_heads", "adapt_fresh_head"} and (
            self.adapt_fresh_head and not self.task_heads
        ):
            problems.append("adapt_fresh_head gives each new task its own G: it needs task_heads")
        trpo_step = (("trpo_retention_weight", "bounds"), ("adapt_embedding_warmup", "holds"))
        for name, what in trpo_step:
            if not skip & {"learner", name} and self.learner == "ppo" and getattr(self, name) > 0:
                problems.append(f"{name} {what} TRPO's step; set it to 0 with learner='ppo'")
        return problems


class DTAILGAN(ContinualAgent):
    """DTAIL-GAN agent (see the module docstring; the arguments are the core's): `train`
    on the source task, then `adapt` to each new task (`ContinualAgent`'s loops), `predict`,
    `embed`, `save` / `DTAILGAN.load`.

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

    # -- the networks, by their DTAIL names ------------------------------------------------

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
        self.aux_optimizer = adam(self._aux_parameters(), lr=self.config.lr)

    def _aux_parameters(self) -> list[nn.Parameter]:
        """What the auxiliary step moves: E and every G (not log σ)."""
        return [*self.embedding.parameters(), *self.generators.parameters()]

    def _optimizers(self, phase: str) -> list[tuple[torch.optim.Optimizer, float]]:
        cfg = self.config
        disc_lr = cfg.adapt_disc_lr if self._adapting(phase) and cfg.adapt_disc_lr else cfg.disc_lr
        return [
            (self.policy_optimizer, cfg.lr),
            (self.aux_optimizer, cfg.lr),
            *((o, disc_lr) for o in self.discriminators.optimizers),
        ]

    def _add_task(self, task: Any, demos: Demonstrations) -> TaskSlot:
        """The core's; a task added by `adapt` starts at `adapt_log_std_init` when set, and
        from a new G with `adapt_fresh_head`."""
        slot = super()._add_task(task, demos)
        cfg = self.config
        if slot.index > 0 and cfg.adapt_log_std_init is not None:
            with torch.no_grad():
                self.policy.log_std[slot.index] = cfg.adapt_log_std_init
        if slot.index > 0 and cfg.adapt_fresh_head:
            self.policy.reset_head(slot.index, seed=self.seed * 1000 + slot.index)
            self._build_optimizers()  # they held the copied G's parameters
        return slot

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

    def _trpo_bc_weight(self, c: int, phase: str) -> float:
        """`adapt_trpo_bc_weight` on the new task's iterations while adapting, else
        `trpo_bc_weight` (the source phase and the reviews of earlier tasks)."""
        cfg = self.config
        if self._new_task_step(c, phase) and cfg.adapt_trpo_bc_weight is not None:
            return cfg.adapt_trpo_bc_weight
        return cfg.trpo_bc_weight

    def _trpo_demo_objective(self, c: int, phase: str) -> Callable[[], torch.Tensor] | None:
        """The core's term for task c, plus on the new task's steps `trpo_rehearsal_weight`
        · the mean of the earlier tasks' demonstration terms."""
        own = super()._trpo_demo_objective(c, phase)
        w = self.config.trpo_rehearsal_weight
        if w == 0 or not self._new_task_step(c, phase):
            return own
        earlier = [s.index for s in self.tasks if s.index != c]  # a new task has some
        terms = [t for j in earlier if (t := self._demo_term(j, w / len(earlier))) is not None]
        if own is not None:
            terms.append(own)
        return lambda: torch.stack([t() for t in terms]).sum()

    def _trpo_actor_parameters(self, c: int, phase: str) -> list[nn.Parameter]:
        """The core's; the new task's G and log σ alone in the first `adapt_embedding_warmup`
        env steps of its phase."""
        warmup = self.config.adapt_embedding_warmup
        if self._new_task_step(c, phase) and self.counters.phases[phase].env_steps < warmup:
            return [*self.head(c).parameters(), self.policy.log_std]
        return super()._trpo_actor_parameters(c, phase)

    def _retention_kl(self, c: int, phase: str) -> Callable[[], torch.Tensor] | None:
        """`trpo_retention_weight` · the earlier tasks' KL on their demonstration states
        (`earlier_tasks_kl`): on the new task's iterations while adapting."""
        w = self.config.trpo_retention_weight
        if w == 0 or not self._new_task_step(c, phase):
            return None
        return earlier_tasks_kl(self.policy, self.tasks, c, w, self.device)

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
        n = len(entries)
        size = cfg.distill_batch_size if n == 1 else max(1, cfg.distill_batch_size // n)
        terms = []
        for (j, pool, _), teacher in zip(entries, self._frozen_actors(), strict=True):
            d = self.tasks[j].obs_dim
            scale = self._aug_scale(self.tasks[j])[:d]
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

    def _begin_adaptation(self, k: int) -> None:
        """With distillation, the anchor of tasks 0..k−1 (`ContinualAgent._make_anchor`):
        their states and the actor as it was when the adaptation to task k began."""
        if self.config.distill_weight > 0:
            self._make_anchor()

    def _auxiliary_update(self, c: int, phase: str, ro: Rollout) -> dict[str, float]:
        """Contrastive loss, the generator's adversarial loss, optional BC (and
        distillation while adapting) on minibatches of task c's demonstration states; then
        the step's KL on the rollout's and the demonstrations' states, bounded by
        `aux_max_kl`. Logs E's spread on the demonstrations (`aux/embedding_cos`) too."""
        cfg = self.config
        adapting = self._adapting(phase)
        distill = adapting and self.anchor is not None
        slot = self.tasks[c]
        assert slot.buffer is not None
        spread = {"aux/embedding_cos": self.embedding_cosine(c)}
        if cfg.aux_steps == 0 or (
            cfg.contrastive_weight == 0
            and cfg.gen_adv_weight == 0
            and cfg.bc_weight == 0
            and not distill
        ):
            return spread
        others = [s for s in self.tasks if s.index != c] if adapting else []
        scale = self._aug_scale(slot)
        disc = self.discriminators[c]
        totals = {"aux/contrastive": 0.0, "aux/generator_adv": 0.0, "aux/bc": 0.0}
        params = self._aux_parameters()
        region = PolicyTrustRegion(
            self.policy,
            c,
            self.tasks.masks[c],
            [spaced(ro.flat("inputs")), spaced(slot.buffer.obs)],
            params,
        )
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
            nn.utils.clip_grad_norm_(params, cfg.max_grad_norm)
            self.aux_optimizer.step()
            for p in disc.parameters():  # D is not trained by the generator's loss
                p.grad = None
        max_kl = None if cfg.aux_max_kl is None else cfg.aux_max_kl * self._step_scale
        (totals["aux/kl_rollout"], totals["aux/kl_demos"]), totals["aux/step_fraction"] = (
            region.bound(max_kl)
        )
        return {**totals, **spread}

    def embedding_cosine(self, task: Any = 0) -> float:
        """Mean pairwise cosine of E over `task`'s demonstration states (up to 1024 evenly
        spaced; logged before each auxiliary step as `aux/embedding_cos`): near 1 when E
        puts them all on one ray, the contrastive loss's degenerate optimum, which leaves G
        little of the state to read (docs/agents.md); near 0 when their directions spread."""
        slot = self.tasks[self._task_index(task)]
        assert slot.buffer is not None
        return self.policy.embedding_cosine(tensor(spaced(slot.buffer.obs), self.device))

    # -- checkpoints ----------------------------------------------------------------------

    def _extra_state(self) -> dict[str, Any]:
        return {"aux_optimizer": self.aux_optimizer.state_dict(), **super()._extra_state()}

    def _load_extra_state(self, state: Mapping[str, Any]) -> None:
        self.aux_optimizer.load_state_dict(state["aux_optimizer"])
        super()._load_extra_state(state)
