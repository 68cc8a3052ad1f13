"""TAIL-GAN (thesis chapter 4): learn a *target task* T from a few demonstrations of it and
many of a *source task* S in the same domain, with the feature alignment of DAIL-GAN
(`dtail.agents.core.alignment`) where the domains are the two tasks (DESIGN.md §4.2).

S and T are trained together from the start (no pre-training). The agent's `TaskSet` holds
both tasks (task 0 = S, task 1 = T; states of each normalized by its own demonstrations);
the policy acts in T only. One iteration (thesis Algorithm 3, our reading):

  1. roll out π in T (the core's rollout; rows keep their step index t);
  2. `disc_updates` rounds of F, then D, then G (`AlignmentNetworks.update`): D separates
     source-demonstration features (→ 1) from target-rollout features (→ 0), L_F pulls
     F(s_S^t, a_S^t) and F(s_T^t, G(f_S)) together at time-aligned steps; **ours** also
     steps the core's target discriminator D_T on (s, a): the 15 target demonstrations (→ 1)
     against target rollouts (→ 0) — the thesis's Algorithm 3 never uses them;
  3. reward r = (1 − β)·softplus(ℓ_align(F(s_T, a_T))) + β·softplus(ℓ_T(s_T, a_T)) with
     β = `target_weight` (ours 0.5; **literal**: β = 0, the source-likeness reward alone);
  4.–5. the core's GAE and TRPO / PPO update of π.

The true env reward is only logged and used by evaluation.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from dtail import rewards
from dtail.agents.core import AdversarialAgent, AdversarialConfig, as_task_ref
from dtail.agents.core.alignment import (
    AlignmentConfig,
    AlignmentNetworks,
    DomainSpec,
    TerminalCounts,
    absorbing_reward,
    aligned_batch,
)
from dtail.agents.core.rollout import Rollout
from dtail.agents.core.tasks import TaskSlot
from dtail.data import Demonstrations, ReplaySample

__all__ = ["TAILGAN", "TAILGANConfig"]

SOURCE, TARGET = 0, 1


@dataclass
class TAILGANConfig(AlignmentConfig):
    """TAIL-GAN's hyper-parameters: the core's (`AdversarialConfig`; π's networks, TRPO /
    PPO, the rollout, and the target discriminator D_T: `disc_hidden`, `disc_input`,
    `disc_grad_penalty`, `agent_pairs`) and the feature alignment's (`AlignmentConfig`,
    as `DAILGANConfig`) and β below. `disc_updates`, `disc_batch_size`, `disc_lr` and
    `disc_replay_rollouts` apply to F, G, D and D_T alike. `agent=tail_gan` is ours,
    `agent=tail_gan_literal` the literal Algorithm 3 (`target_weight: 0`)."""

    target_weight: float = 0.5
    """β in [0, 1]: the reward is (1 − β)·(source-likeness reward of the aligned D) +
    β·(target-demonstration reward of D_T). 0: the literal Algorithm 3 (D_T not trained)."""

    _label: ClassVar[str] = "TAIL-GAN"
    _unit: ClassVar[tuple[str, ...]] = (*AlignmentConfig._unit, "target_weight")


def _cut(s: ReplaySample, slot: TaskSlot) -> ReplaySample:
    """Rows of the padded layout cut to `slot`'s own state and action sizes (F's input)."""
    return s._replace(obs=s.obs[:, : slot.obs_dim], act=s.act[:, : slot.act_dim])


class TAILGAN(AdversarialAgent):
    """Task-adaptive imitation: π acts in `target_task`, rewarded for looking like the
    source demonstrations through aligned features and (ours) like the target
    demonstrations through D_T (see the module docstring).

    Args:
        source_task: the source task S: a dtail env name or ``{"name": ..., "physics":
            {...}}``.
        source_demos: demonstrations of S (thesis: 30).
        target_task: the target task T, in the same domain kind (Box or Discrete actions).
        target_demos: demonstrations of T (thesis: 15).
        config: `TAILGANConfig` or a mapping; None: the defaults (ours).
        seed: seeds network initialization, sampling, action noise and env resets.
        tensorboard_log: folder for TensorBoard scalars (None: no logging).
        verbose: 0 silent, 1 progress bar.

    `predict(obs, task=...)` acts in the target by default (task 1; its name or mapping
    also work). Raises `ValueError` before any work when S and T are the same task with the
    same physics, when `lam < 0` or `target_weight` lies outside [0, 1], or when the
    demonstrations do not fit their tasks.

    Example::

        agent = TAILGAN("pendulum", demos_s, "cartpole-continuous", demos_t, seed=0)
        agent.train(480_000)
        action, _ = agent.predict(obs, deterministic=True)
        agent.save("tail.pt"); agent = TAILGAN.load("tail.pt")
    """

    config_class = TAILGANConfig
    name = "TAIL-GAN"
    checkpoint_format = "dtail.TAILGAN"
    phase_names = ("train",)
    acting_tasks = (TARGET,)  # the source's demonstrations only shape the reward
    config: TAILGANConfig

    def __init__(
        self,
        source_task: Any,
        source_demos: Demonstrations,
        target_task: Any,
        target_demos: Demonstrations,
        *,
        config: TAILGANConfig | Mapping[str, Any] | None = None,
        seed: int = 0,
        tensorboard_log: str | os.PathLike[str] | None = None,
        verbose: int = 0,
    ) -> None:
        source_ref, target_ref = as_task_ref(source_task), as_task_ref(target_task)
        if source_ref == target_ref:
            raise ValueError(
                f"source and target are the same task with the same physics "
                f"({source_ref.to_dict()}); TAIL-GAN adapts between two tasks (use GAIL for one)"
            )
        for what, d in (("source_demos", source_demos), ("target_demos", target_demos)):
            if not isinstance(d, Demonstrations):
                raise TypeError(
                    f"{what} must be a dtail.data.Demonstrations, got {type(d).__name__}"
                )
        super().__init__(
            source_ref,
            source_demos,
            config=config,
            seed=seed,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
        )
        super()._add_task(target_ref, target_demos)  # checks the demos against the env
        cfg = self.config
        self.alignment = AlignmentNetworks(
            [DomainSpec.of(self.source), DomainSpec.of(self.target)],
            learner=TARGET,
            size=cfg.size,
            inputs=cfg.inputs,
            lr=cfg.disc_lr,
            tau=cfg.gumbel_tau,
            activation=cfg.activation,
        ).to(self.device)
        #: `absorbing`: ℓ_abs of the aligned D (source demos) and of D_T (target demos)
        self.terminal_counts = TerminalCounts([source_demos, target_demos])

    @property
    def target(self) -> TaskSlot:
        """The target task's slot (task 1; `source` is task 0)."""
        return self.tasks[TARGET]

    def _acting_tasks(self) -> list[int]:
        """π acts in the target task only: the curve evaluation and `selection: demo_loss`
        (its target demonstrations) skip the source task."""
        return [TARGET]

    def _add_task(self, task: Any, demos: Demonstrations) -> TaskSlot:
        """`load` re-adds the checkpoint's tasks after the first; the constructor already
        added the target, so this only checks that it is the same."""
        if as_task_ref(task) != self.target.ref:
            raise ValueError(
                f"this TAIL-GAN agent's target is {self.target.ref.to_dict()}, "
                f"not {as_task_ref(task).to_dict()}"
            )
        return self.target

    def predict(
        self,
        observation: Any,
        *,
        task: Any = TARGET,
        deterministic: bool = True,
        state: Any = None,
        episode_start: Any = None,
    ) -> tuple[np.ndarray, None]:
        """Actions for native observations of `task` (default: the target; its index 1,
        name or mapping), SB3-style `(action, None)`."""
        return super().predict(
            observation,
            task=task,
            deterministic=deterministic,
            state=state,
            episode_start=episode_start,
        )

    def _optimizers(self, phase: str) -> list[Any]:
        return [
            *super()._optimizers(phase),
            *((o, self.config.disc_lr) for o in self.alignment.optimizers.values()),
        ]

    # -- what TAIL-GAN changes in the iteration ---------------------------------------------

    def _update_discriminator(self, c: int, ro: Rollout) -> dict[str, float]:
        """2. F, then D, then G on source demonstration rows, target rollout rows and target
        rows at the step index aligned with each source row; then (β > 0) D_T's steps."""
        cfg = self.config
        src, tgt = self.source, self.target
        demos = src.buffer
        assert demos is not None
        replay = self._replays[c]
        stats: dict[str, float] = {}
        if cfg.disc_updates > 0:  # the learner's terminations, as the discriminators' data
            self.terminal_counts.observe(ro)
        for _ in range(cfg.disc_updates if cfg.train_networks else 0):
            e, a, paired, keep, gumbel = aligned_batch(
                demos,
                replay,
                batch_size=cfg.disc_batch_size,
                expert=DomainSpec.of(src),
                learner=DomainSpec.of(tgt),
                pairing=cfg.pairing,
                rng=self._rng,
            )
            stats = self.alignment.update(
                _cut(e, src),
                SOURCE,
                _cut(a, tgt),
                _cut(paired, tgt),
                keep,
                lam=cfg.lam,
                gumbel=gumbel,
                grad_penalty=cfg.disc_grad_penalty,
                max_grad_norm=cfg.max_grad_norm,
                spread=cfg.feature_spread,
                max_accuracy=cfg.disc_max_accuracy,
            )
        if cfg.target_weight > 0 and cfg.train_networks:
            target_stats = super()._update_discriminator(c, ro)
            stats.update({f"target_{k}": v for k, v in target_stats.items()})
        if cfg.absorbing:
            stats["align/absorbing_logit"] = self.terminal_counts.logit(SOURCE)
            stats["target_disc/absorbing_logit"] = self.terminal_counts.logit(TARGET)
        return stats

    def _rewards(self, ro: Rollout) -> tuple[np.ndarray, np.ndarray | None]:
        """(source-likeness reward, target-demonstration reward or None when β = 0) of the
        rollout's pairs, flat, before normalization."""
        return self._rewards_of(ro.flat("inputs"), ro.flat("actions"))

    def _rewards_of(self, x: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """`_rewards` of rows of target inputs `x` and actions `a` in the padded layout."""
        kind: Any = self.config.reward_kind  # "gail" | "airl" | "logd", checked by the config
        tgt = self.target
        logits = self.alignment.logits(x[:, : tgt.obs_dim], a[:, : tgt.act_dim], TARGET)
        r_align = rewards.from_logits(logits, kind)
        if self.config.target_weight == 0:
            return r_align, None
        disc = self.discriminators
        return r_align, disc.reward(disc.inputs(x, a, TARGET), TARGET, kind)

    def _mixed(self, r_align: Any, r_target: Any) -> Any:
        """(1 − β)·r_align + β·r_target; r_align alone when r_target is None (β = 0)."""
        if r_target is None:
            return r_align
        beta = self.config.target_weight
        return (1.0 - beta) * r_align + beta * r_target

    def _learned_reward(self, c: int, ro: Rollout) -> np.ndarray:
        """3. r = (1 − β)·softplus(ℓ_align) + β·softplus(ℓ_T) (`reward_kind`: or ℓ, or log D);
        with `absorbing`, each terminal step also earns γ/(1 − γ)·r(absorbing state), r of
        the absorbing state mixed the same way."""
        cfg = self.config
        rew = self._mixed(*self._rewards(ro))
        rew = rew.astype(np.float32).reshape(ro.inputs.shape[:2])

        def from_counts() -> float:
            kind: Any = cfg.reward_kind
            counts = self.terminal_counts
            ells = np.float32([counts.logit(SOURCE), counts.logit(TARGET)])
            r_src, r_tgt = (float(r) for r in rewards.from_logits(ells, kind))
            return self._mixed(r_src, None if cfg.target_weight == 0 else r_tgt)

        r_abs = absorbing_reward(cfg, rew, from_counts)
        return self._shaped(c, rew, ro, absorbing_reward=r_abs)

    # -- training ---------------------------------------------------------------------------

    def train(
        self,
        total_timesteps: int,
        *,
        checkpoint_path: str | os.PathLike[str] | None = None,
        checkpoint_every: int = 10,
        callback: Callable[[TAILGAN, dict[str, float]], bool | None] | None = None,
    ) -> TAILGAN:
        """Trains F, G, D (and D_T) and π together until the training phase has
        `total_timesteps` env steps in the target task (a resumed agent continues where it
        stopped); checkpoints every `checkpoint_every` iterations and at the end when
        `checkpoint_path` is given; `callback(agent, stats)` returning False stops."""
        self._check_steps(total_timesteps, checkpoint_every)
        return self._loop(
            "train", total_timesteps, lambda: TARGET, checkpoint_path, checkpoint_every, callback
        )

    # -- checkpoints ------------------------------------------------------------------------

    def _extra_state(self) -> dict[str, Any]:
        return {
            "alignment": self.alignment.full_state(),
            "terminal_counts": self.terminal_counts.state(),
        }

    def _load_extra_state(self, state: Mapping[str, Any]) -> None:
        self.alignment.load_full_state(state["alignment"])
        self.terminal_counts.load(state.get("terminal_counts"))

    @classmethod
    def _checkpoint_keys(cls) -> dict[str, type | tuple[type, ...]]:
        return {**super()._checkpoint_keys(), "alignment": dict}

    @classmethod
    def _construct(
        cls,
        state: Mapping[str, Any],
        demos: Demonstrations | None,
        *,
        config: AdversarialConfig,
        tensorboard_log: str | os.PathLike[str] | None,
        verbose: int,
    ) -> TAILGAN:
        from dtail.agents.core.checkpoint import demos_from_bytes

        tasks = state["tasks"]
        if len(tasks) != 2:
            raise ValueError(f"'tasks' holds {len(tasks)} tasks, TAIL-GAN has 2 (source, target)")
        target_demos = demos_from_bytes(
            tasks[TARGET]["demos"], source="the checkpoint's target demonstrations"
        )
        return cls(
            tasks[SOURCE]["ref"],
            demos,  # type: ignore[arg-type]  # None: refused by the constructor
            tasks[TARGET]["ref"],
            target_demos,
            config=config,  # type: ignore[arg-type]
            seed=state["seed"],
            tensorboard_log=tensorboard_log,
            verbose=verbose,
        )
