"""DAIL-GAN (thesis chapter 3): learn a task in a *learner domain* from demonstrations
recorded in another *expert domain* (other physics or embodiment, other state and action
spaces), with no demonstrations in the learner domain (DESIGN.md §4.2).

On the adversarial core, DAIL-GAN replaces the core's discriminator by the feature
alignment of `dtail.agents.core.alignment` — F: (s, a) → f over both domains, G: f → a_L,
D: f → ℓ, and L_F between expert and learner transitions paired at the same step index —
and keeps everything else: the learner policy π_L (the core's `Policy`, on the learner's
states alone) is trained by TRPO (default, as the thesis) or PPO on the reward
softplus(ℓ(F(s_L, a_L))). One iteration (thesis Algorithm 2):

  1. roll out π_L in the learner domain (the core's rollout; rows keep their step index t);
  2. update F, then D, then G (`disc_updates` rounds of `AlignmentNetworks.update`);
  3. reward the rollout with softplus(D(F(s_L, a_L))) (the thesis prints −log D(F(s_E, a_E)),
     which does not depend on the learner's action: a typo for GAIL's −log(1 − D));
  4.–5. the core's GAE and TRPO / PPO update of π_L.

The learner domain has no demonstrations: its states are normalized by its observation
space's finite bounds (`dtail.agents.core.tasks.ENV_ONLY`); the expert's by its
demonstrations. The true env reward is only logged and used by evaluation.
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
from dtail.agents.core.checkpoint import demos_bytes, demos_from_bytes
from dtail.agents.core.rollout import Rollout
from dtail.agents.core.tasks import ENV_ONLY, TaskSet, TaskSlot
from dtail.data import Demonstrations, ReplayBuffer, RunningMeanStd

__all__ = ["DAILGAN", "DAILGANConfig"]


@dataclass
class DAILGANConfig(AlignmentConfig):
    """DAIL-GAN's hyper-parameters: the core's (`AdversarialConfig`; π_L's networks, TRPO /
    PPO, the rollout) and the feature alignment's (`AlignmentConfig`: λ, pairing, inputs,
    size, τ). The core's `disc_updates`,
    `disc_batch_size`, `disc_lr`, `disc_grad_penalty` and `disc_replay_rollouts` apply to
    F, G and D (rounds per iteration, rows per round, Adam learning rate, R1 penalty on D's
    expert features, learner rollouts kept as D's negatives); `disc_hidden` and
    `disc_input` do not (sizes come from `size`, D reads features). `agent=dail_gan_thesis`
    is the thesis's settings, `agent=dail_gan` ours."""

    disc_grad_penalty: float = 0.0
    """R1 penalty weight on D's expert features (0: none, the thesis)."""
    learner_obs_norm: str = "bounds"
    """How π_L's states are normalized: by the learner's observation space's finite bounds
    (`bounds`), or by the expert demonstrations' statistics (`expert`: only where the two
    domains have the same spaces — the BC anchor's states then read like BC's)."""

    _label: ClassVar[str] = "DAIL-GAN"
    _choices: ClassVar[dict[str, tuple[str, ...]]] = {
        **AlignmentConfig._choices,
        "learner_obs_norm": ("bounds", "expert"),
        # no learner-domain demonstrations for "demo_loss" to compare π_L with
        "selection": ("final", "oracle"),
    }
    _nonnegative: ClassVar[tuple[str, ...]] = (
        *AlignmentConfig._nonnegative,
        "disc_grad_penalty",
    )

    def _value_problems(self, skip: set[str]) -> list[str]:
        problems = super()._value_problems(skip)
        if (
            not skip & {"anchor_pretrain_epochs", "ppo_bc_weight", "trpo_bc_weight"}
            and self.anchor_pretrain_epochs > 0
            and self.ppo_bc_weight == 0
            and self.trpo_bc_weight == 0
        ):
            problems.append(
                "anchor_pretrain_epochs > 0 pre-trains the BC anchor: set ppo_bc_weight > 0 "
                "(or trpo_bc_weight > 0 with learner='trpo')"
            )
        if "agent_pairs" not in skip and self.agent_pairs != "rollout":
            problems.append(
                f"agent_pairs must be 'rollout' for DAIL-GAN (D's negatives are the learner's "
                f"rollouts), got {self.agent_pairs!r}"
            )
        return problems


class DAILGAN(AdversarialAgent):
    """Domain-adaptive imitation: π_L acts in `learner_task` and imitates demonstrations of
    `expert_task` through aligned features (see the module docstring).

    Args:
        expert_task: the expert domain: a dtail env name or ``{"name": ..., "physics":
            {...}}`` (Box or Discrete actions).
        expert_demos: demonstrations of `expert_task`.
        learner_task: the learner domain (no demonstrations; only its env is used).
        config: `DAILGANConfig` or a mapping; None: the defaults.
        seed: seeds network initialization, sampling, action noise and env resets.
        tensorboard_log: folder for TensorBoard scalars (None: no logging).
        verbose: 0 silent, 1 progress bar.

    `predict(obs, task=0)` acts in the learner domain (its only task). Raises `ValueError`
    before any work when expert and learner are the same task with the same physics, when
    `lam < 0`, or when the demonstrations do not fit `expert_task`.

    Example::

        agent = DAILGAN("pendulum", demos, "cartpole", config={"lam": 1.0}, seed=0)
        agent.train(500_000)
        action, _ = agent.predict(obs, deterministic=True)
        agent.save("dail.pt"); agent = DAILGAN.load("dail.pt")
    """

    config_class = DAILGANConfig
    name = "DAIL-GAN"
    checkpoint_format = "dtail.DAILGAN"
    phase_names = ("train",)
    config: DAILGANConfig

    def __init__(
        self,
        expert_task: Any,
        expert_demos: Demonstrations,
        learner_task: Any,
        *,
        config: DAILGANConfig | Mapping[str, Any] | None = None,
        seed: int = 0,
        tensorboard_log: str | os.PathLike[str] | None = None,
        verbose: int = 0,
    ) -> None:
        expert_ref, learner_ref = as_task_ref(expert_task), as_task_ref(learner_task)
        if expert_ref == learner_ref:
            raise ValueError(
                f"expert and learner domains are the same task with the same physics "
                f"({expert_ref.to_dict()}); DAIL-GAN adapts across domains (use GAIL within one)"
            )
        if not isinstance(expert_demos, Demonstrations):
            raise TypeError(
                "expert_demos must be a dtail.data.Demonstrations, got "
                f"{type(expert_demos).__name__}"
            )
        super().__init__(
            learner_ref,
            ENV_ONLY,  # type: ignore[arg-type]
            config=config,
            seed=seed,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
        )
        cfg = self.config
        self.expert_tasks = TaskSet(
            seed=self.seed,
            obs_norm_epsilon=cfg.obs_norm_epsilon,
            obs_clip=cfg.obs_clip,
            allow_discrete=True,
        )
        self.expert_tasks.add(expert_ref, expert_demos)  # checks the demos against the env
        self.alignment = AlignmentNetworks(
            [DomainSpec.of(self.expert), DomainSpec.of(self.learner)],
            learner=1,
            size=cfg.size,
            inputs=cfg.inputs,
            lr=cfg.disc_lr,
            tau=cfg.gumbel_tau,
            activation=cfg.activation,
        ).to(self.device)
        self.terminal_counts = TerminalCounts([expert_demos])  # `absorbing`: ℓ_abs
        self.anchor: ReplayBuffer | None = None  # the BC anchor's: expert rows, as learner rows
        if cfg.learner_obs_norm == "expert":
            self._check_same_spaces("learner_obs_norm: expert")
            rms = self.expert.obs_rms
            assert rms is not None
            self.learner.obs_rms = RunningMeanStd(rms.shape)
            self.learner.obs_rms.load_state_dict(rms.state_dict())
        anchored = [f"{n} > 0" for n in ("ppo_bc_weight", "trpo_bc_weight") if getattr(cfg, n) > 0]
        if anchored:
            self._check_same_spaces(anchored[0])
            demos = self.expert.demos
            self.anchor = self.tasks.demo_buffer(self.learner, demos, seed=self.seed * 1009 + 91)

    def _check_same_spaces(self, what: str) -> None:
        """A named `ValueError` unless the two domains have the same observation and action
        spaces (Table 3.4's physics shifts; not Table 3.3's embodiments)."""
        e, le = self.expert, self.learner
        if (e.obs_dim, e.act_dim, e.discrete) != (le.obs_dim, le.act_dim, le.discrete) or not (
            np.array_equal(e.act_low, le.act_low) and np.array_equal(e.act_high, le.act_high)
        ):
            raise ValueError(
                f"{what} uses the expert-domain demonstrations in the learner domain as they "
                f"are, which needs the same spaces: {e.ref.name!r} has {e.obs_dim} states / "
                f"{e.act_dim} actions, {le.ref.name!r} {le.obs_dim} / {le.act_dim}"
            )

    def _bc_buffer(self, c: int) -> ReplayBuffer | None:
        """The anchor's rows (`ppo_bc_weight` or `trpo_bc_weight` > 0): the expert-domain
        demonstrations cloned in the learner domain as they are, encoded with the learner's
        state normalization."""
        return self.anchor

    @property
    def expert(self) -> TaskSlot:
        """The expert domain's slot (its demonstrations, encoded in `buffer`)."""
        return self.expert_tasks[0]

    @property
    def learner(self) -> TaskSlot:
        """The learner domain's slot (task 0 of `predict`)."""
        return self.tasks[0]

    def _optimizers(self, phase: str) -> list[Any]:
        return [
            *super()._optimizers(phase),
            *((o, self.config.disc_lr) for o in self.alignment.optimizers.values()),
        ]

    # -- what DAIL-GAN changes in the iteration ---------------------------------------------

    def _update_discriminator(self, c: int, ro: Rollout) -> dict[str, float]:
        """2. F, then D, then G, on expert demonstration rows, learner rollout rows and
        learner rows at the step index aligned with each expert row."""
        cfg = self.config
        demos = self.expert.buffer
        assert demos is not None
        replay = self._replays[c]
        stats: dict[str, float] = {}
        if cfg.disc_updates > 0:  # the learner's terminations, as D's data
            self.terminal_counts.observe(ro)
        for _ in range(cfg.disc_updates if cfg.train_networks else 0):
            e, a, paired, keep, gumbel = aligned_batch(
                demos,
                replay,
                batch_size=cfg.disc_batch_size,
                expert=DomainSpec.of(self.expert),
                learner=DomainSpec.of(self.learner),
                pairing=cfg.pairing,
                rng=self._rng,
            )
            stats = self.alignment.update(
                e,
                0,
                a,
                paired,
                keep,
                lam=cfg.lam,
                gumbel=gumbel,
                grad_penalty=cfg.disc_grad_penalty,
                max_grad_norm=cfg.max_grad_norm,
                spread=cfg.feature_spread,
                max_accuracy=cfg.disc_max_accuracy,
            )
        if cfg.absorbing:
            stats["align/absorbing_logit"] = self.terminal_counts.logit()
        return stats

    def _learned_reward(self, c: int, ro: Rollout) -> np.ndarray:
        """3. r = softplus(D(F(s_L, a_L))) (`reward_kind`: or ℓ, or log D) of the rollout;
        with `absorbing`, each terminal step also earns γ/(1 − γ)·r(absorbing state)."""
        logits = self.alignment.logits(ro.flat("inputs"), ro.flat("actions"), 1)
        kind: Any = self.config.reward_kind  # "gail" | "airl" | "logd", checked by the config
        rew = rewards.from_logits(logits, kind).reshape(ro.inputs.shape[:2])
        ell = self.terminal_counts.logit
        r_abs = absorbing_reward(
            self.config, rew, lambda: float(rewards.from_logits(np.float32([ell()]), kind)[0])
        )
        return self._shaped(c, rew, ro, absorbing_reward=r_abs)

    # -- training ---------------------------------------------------------------------------

    def train(
        self,
        total_timesteps: int,
        *,
        checkpoint_path: str | os.PathLike[str] | None = None,
        checkpoint_every: int = 10,
        callback: Callable[[DAILGAN, dict[str, float]], bool | None] | None = None,
    ) -> DAILGAN:
        """Trains π_L until the training phase has `total_timesteps` env steps in the learner
        domain (a resumed agent continues where it stopped); checkpoints every
        `checkpoint_every` iterations and at the end when `checkpoint_path` is given;
        `callback(agent, stats)` returning False stops."""
        self._check_steps(total_timesteps, checkpoint_every)
        return self._loop(
            "train", total_timesteps, lambda: 0, checkpoint_path, checkpoint_every, callback
        )

    # -- checkpoints ------------------------------------------------------------------------

    def _extra_state(self) -> dict[str, Any]:
        buf = self.expert.buffer
        assert buf is not None
        return {
            "expert": {
                "ref": self.expert.ref.to_dict(),
                "demos": demos_bytes(self.expert.demos),  # type: ignore[arg-type]
                "buffer_rng": buf.get_rng_state(),
            },
            "anchor_rng": None if self.anchor is None else self.anchor.get_rng_state(),
            "alignment": self.alignment.full_state(),
            "terminal_counts": self.terminal_counts.state(),
        }

    def _load_extra_state(self, state: Mapping[str, Any]) -> None:
        self.alignment.load_full_state(state["alignment"])
        self.terminal_counts.load(state.get("terminal_counts"))
        buf = self.expert.buffer
        assert buf is not None
        buf.set_rng_state(state["expert"]["buffer_rng"])
        if self.anchor is not None and state.get("anchor_rng") is not None:
            self.anchor.set_rng_state(state["anchor_rng"])

    @classmethod
    def _checkpoint_keys(cls) -> dict[str, type | tuple[type, ...]]:
        return {**super()._checkpoint_keys(), "expert": dict, "alignment": dict}

    @classmethod
    def _construct(
        cls,
        state: Mapping[str, Any],
        demos: Demonstrations | None,
        *,
        config: AdversarialConfig,
        tensorboard_log: str | os.PathLike[str] | None,
        verbose: int,
    ) -> DAILGAN:
        expert = state["expert"]
        return cls(
            expert["ref"],
            demos_from_bytes(expert["demos"], source="the checkpoint's expert demonstrations"),
            state["tasks"][0]["ref"],
            config=config,  # type: ignore[arg-type]
            seed=state["seed"],
            tensorboard_log=tensorboard_log,
            verbose=verbose,
        )
