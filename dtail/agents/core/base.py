"""The adversarial imitation agent that DTAIL-GAN, GAIL (and DAIL-GAN / TAIL-GAN) extend.

One iteration on a task c reads like the algorithm box:

  1. roll π out in c's envs (vectorized over a pool, Rust forwards);
  2. update D_c: the task's expert demonstration pairs (→ 1) against agent pairs (→ 0) —
     the last few rollouts (a Rust ring buffer) and/or generated pairs (ŝ, G(E(ŝ)));
  3. label the rollout with the learned reward softplus(ℓ) (or ℓ) — never the env's reward;
  4. advantages by the Rust GAE;
  5. the policy update: PPO or TRPO (`config.learner`), plus the terms a subclass adds to
     every PPO minibatch (`_extra_policy_loss`);
  6. the agent's own auxiliary update (`_auxiliary_update`; nothing here).

A subclass states only what differs: its config class, its checkpoint format name, the
hooks above, and its own state (`_extra_state` / `_load_extra_state`). Training loops
(`_loop`), evaluation during training, selection of the reported policy, TensorBoard,
checkpoints that resume bit-exactly and `predict` live here.
"""

from __future__ import annotations

import copy
import functools
import numbers
import os
import time
import warnings
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, ClassVar, TypeVar

import numpy as np
import torch

from dtail.agents.core import callbacks
from dtail.agents.core.checkpoint import (
    buffer_bytes,
    buffer_from_bytes,
    demos_bytes,
    demos_from_bytes,
    read_checkpoint,
    require_keys,
    restoring,
    write_checkpoint,
)
from dtail.agents.core.config import ConfigDict
from dtail.agents.core.device import DEVICES, is_device_name, resolve_device, tensor
from dtail.agents.core.discriminator import Discriminators
from dtail.agents.core.envpool import EnvPool, make_env_pool
from dtail.agents.core.learners import (
    LR_SCHEDULES,
    PPOStats,
    adam,
    ppo_update,
    schedule_factor,
    schedule_lr,
    trpo_update,
)
from dtail.agents.core.policy import Policy, PolicyPredictor
from dtail.agents.core.rollout import Actor, Rollout, collect_rollout, with_absorbing
from dtail.agents.core.tasks import TaskSet, TaskSlot
from dtail.data import Demonstrations, ReplayBuffer
from dtail.eval.seeds import CURVE_BASE_SEED_OFFSET, EVAL_SEEDS_PER_RUN
from dtail.rl import gae

__all__ = ["AGENT_SEED_LIMIT", "AdversarialAgent", "AdversarialConfig", "check_agent_seed"]

TRPO_BC_ROWS = 2048
"""Demonstration pairs drawn for each TRPO step's `trpo_bc_weight` term."""

A = TypeVar("A", bound="AdversarialAgent")
C = TypeVar("C", bound="AdversarialConfig")


@dataclass
class AdversarialConfig(ConfigDict):
    """Hyper-parameters shared by the adversarial agents (each agent's config extends it)."""

    embedding_dim: int = 64
    """Size of the policy's embedding z = E(s) (DTAIL-GAN's task embedding)."""
    embedding_hidden: tuple[int, ...] = (64, 64)
    """Hidden layers of E."""
    generator_hidden: tuple[int, ...] = (64,)
    """Hidden layers of the action generator G: z → a."""
    critic_hidden: tuple[int, ...] = (64, 64)
    """Hidden layers of the critic V(s, task)."""
    disc_hidden: tuple[int, ...] = (64, 64)
    """Hidden layers of each discriminator."""
    activation: str = "tanh"
    """Hidden activation of every network: tanh or relu."""
    disc_input: str = "state_action"
    """What D sees: "action" (the DTAIL-GAN thesis), "state_action" (GAIL) or "state" (the
    state alone: imitation from observations, for learners whose dynamics differ from the
    expert's; D's negatives must then be the rollouts, `agent_pairs: rollout`)."""
    agent_pairs: str = "rollout"
    """D's negatives: "rollout" (s, a), "generated" (ŝ, G(E(ŝ))) or "both"."""
    learner: str = "ppo"
    """The policy's optimizer: "ppo" or "trpo" (the thesis's chapter-3 optimizer)."""
    lr: float = 3e-4
    """Adam learning rate of the policy and critic (TRPO: of the critic)."""
    disc_lr: float = 3e-4
    """Adam learning rate of the discriminators."""
    lr_schedule: str = "constant"
    """"constant", or "linear": every step size decays linearly to 0 over each phase: the
    learning rates and, with `learner: trpo`, the trust region's KL bound `trpo_max_kl`, so
    the policy and the reward settle by the end of a phase."""
    selection: str = "final"
    """Which policy a phase ends with: "final"; "demo_loss" (actions closest to the
    demonstrations' at the evaluation points, no env signal); "demo_states" (evaluation
    episodes whose states are closest, step by step, to the demonstrations': the states
    reached, no reward or success); "oracle" (best true success on the curve seeds — an
    oracle, marked as such in results). See dtail.agents.core.callbacks."""
    n_envs: int = 8
    """Parallel envs per task."""
    env_workers: int = 0
    """Worker processes that each roll out a share of each task's `n_envs` envs for the
    whole rollout (the policy's forward included) while this process rolls out the rest
    (0: this process steps them all). The rollouts are the same either way; on free cores,
    workers shorten the env time of Python-heavy envs (Meta-World, Adroit;
    docs/benchmarks.md). Training only: evaluation episodes run in this process. A script
    using them needs the ``if __name__ == "__main__":`` guard (the workers start with
    forkserver)."""
    n_steps: int | None = None
    """Steps per env per iteration; None: the task's horizon (one episode length)."""
    gamma: float = 0.99
    """Discount of the learned reward."""
    target_gamma: float | None = None
    """Discount of the iterations on tasks added after the first (None: gamma); tasks may
    need their own (Pendulum 0.9, CartPole 0.99)."""
    gae_lambda: float = 0.95
    """GAE λ."""
    n_epochs: int = 10
    """PPO epochs per iteration."""
    batch_size: int = 256
    """PPO minibatch size (TRPO: the critic's)."""
    clip_range: float = 0.2
    """PPO clipping ε."""
    ent_coef: float = 0.0
    """Entropy bonus weight: in PPO's loss, and in TRPO's surrogate (the objective its step
    ascends and its line search must improve)."""
    vf_coef: float = 0.5
    """Value loss weight (PPO)."""
    max_grad_norm: float = 0.5
    """Gradient-norm clip of every update."""
    target_kl: float | None = 0.02
    """PPO: stop epochs early past 1.5 × this KL (None: never)."""
    trpo_max_kl: float = 0.01
    """TRPO: the trust region's KL bound."""
    trpo_cg_iters: int = 15
    """TRPO: conjugate-gradient iterations."""
    trpo_cg_damping: float = 0.1
    """TRPO: damping added to the Fisher-vector products."""
    trpo_line_search_steps: int = 10
    """TRPO: backtracking steps of the line search."""
    trpo_line_search_shrink: float = 0.8
    """TRPO: step shrinking factor per line-search step."""
    trpo_critic_epochs: int = 10
    """TRPO: Adam epochs of the critic per iteration."""
    log_std_init: float = -0.5
    """Initial log σ of the policy (Box actions)."""
    disc_updates: int = 2
    """Discriminator steps per iteration."""
    disc_replay_rollouts: int = 4
    """D's agent samples come from the last this-many rollouts of the task (a Rust ring
    buffer), which keeps D from overfitting the current policy."""
    disc_grad_penalty: float = 1.0
    """Weight of the gradient penalty ‖∇ℓ‖² on expert inputs (R1), which smooths the reward."""
    disc_batch_size: int = 512
    """Expert and agent samples per discriminator step."""
    disc_max_accuracy: float = 1.0
    """A balance rule for the adversarial game: a discriminator step whose batch D already
    classifies with an accuracy (the mean of its expert and its agent accuracy, before the
    step) above this is skipped, and so is the adversarial part of the feature extractor's
    step where an agent has one (DAIL-GAN, TAIL-GAN: F descends D's loss too). A D that
    separates every pair gives every learner pair a reward near 0, which normalization turns
    into noise. 1.0 (the default, the thesis): never skipped. In [0.5, 1]."""
    reward_freeze_at: float = 1.0
    """Fraction of each phase's env steps after which the networks of the learned reward
    (D; the agents' own F, G, D_T) stop training, so the policy optimizes a fixed reward for
    the rest of the phase. 1.0: never (the default; what every reported row used before)."""
    reward_kind: str = "gail"
    """Learner reward: "gail" softplus(ℓ) ≥ 0, "airl" ℓ, or "logd" log D = −softplus(−ℓ) ≤ 0
    (`dtail.rewards`)."""
    normalize_reward: bool = False
    """Divide the learned reward by the running std of its discounted return (per task, as
    SB3's VecNormalize does with env rewards), which keeps PPO's step size steady while D's
    logits drift."""
    ppo_bc_weight: float = 0.0
    """Weight of a behaviour-cloning term w · mean ‖G(E(s)) − a‖² on a minibatch of the
    current task's demonstration pairs, added to every PPO minibatch loss: an anchor to the
    expert's actions that damps the adversarial oscillation (0: off, plain GAIL / thesis)."""
    anchor_pretrain_epochs: int = 0
    """Epochs of behaviour cloning (the BC loss of `ppo_bc_weight`, on the rows the agent
    clones: its first task's demonstrations) before the agent's first iteration, so the
    policy starts from a BC fit instead of its initialization (0: none, the thesis). Once per
    agent: a later task's phase starts from where the earlier one ended."""
    anchor_pretrain_lr: float = 1e-3
    """Adam learning rate of that pre-training (its own optimizer, dropped afterwards)."""
    anchor_pretrain_lr_schedule: str = "constant"
    """"constant", or "linear": the pre-training's rate decays from `anchor_pretrain_lr` to 0
    (as BC's `lr_schedule`), so the policy starts at a minimum of the BC loss."""
    trpo_bc_weight: float = 0.0
    """TRPO's demonstration term (DAPG's augmented gradient, Rajeswaran et al. 2018):
    w · mean log π(a | s) over `TRPO_BC_ROWS` pairs drawn from the rows BC would clone (the
    current task's demonstrations), added to the surrogate that TRPO's natural-gradient step
    ascends and its line search must improve; w is in the units of the batch-normalized
    advantages. The TRPO counterpart of `ppo_bc_weight` (0: off, the thesis)."""
    trpo_bc_schedule: str = "constant"
    """"constant", or "linear": `trpo_bc_weight` decays to 0 over each phase (DAPG decays
    its weight geometrically)."""
    trpo_bc_form: str = "log_prob"
    """The form of that term: "log_prob" (DAPG's, w · mean log π(a | s): it pulls the mean
    to the demonstrated actions and narrows σ around them), or "mse" (−w · mean ‖μ(s) − a‖²
    over the real action dimensions, the BC loss of `ppo_bc_weight`: it moves the mean only
    and leaves σ, the exploration, to TRPO). A Discrete task has no mean: "mse" reads as
    its negative log-likelihood there, the BC loss of that space."""
    obs_norm_epsilon: float = 1e-4
    """Added to the demos' state variance before normalizing."""
    obs_clip: float = 10.0
    """Normalized states are clipped to ±obs_clip."""
    eval_every: int = 5
    """Evaluate every task seen so far every this many iterations (0: never); selection
    ("demo_loss", "demo_states", "oracle") runs at the same points."""
    eval_episodes: int = 10
    """Episodes per task of each evaluation during training (held-out seeds)."""
    device: str = "cpu"
    """Where the torch parts (networks, updates) run: "cpu", "cuda", "cuda:N" or "auto"
    (CUDA when present). Rollouts and evaluation exchange NumPy arrays either way."""

    _label: ClassVar[str] = "adversarial-agent"
    _choices: ClassVar[dict[str, tuple[str, ...]]] = {
        "disc_input": ("action", "state", "state_action"),
        "agent_pairs": ("rollout", "generated", "both"),
        "reward_kind": ("gail", "airl", "logd"),
        "lr_schedule": LR_SCHEDULES,
        "anchor_pretrain_lr_schedule": LR_SCHEDULES,
        "trpo_bc_schedule": LR_SCHEDULES,
        "trpo_bc_form": ("log_prob", "mse"),
        "activation": ("tanh", "relu"),
        "learner": ("ppo", "trpo"),
        "selection": callbacks.SELECTIONS,
    }
    _positive_ints: ClassVar[tuple[str, ...]] = (
        "embedding_dim",
        "n_envs",
        "n_epochs",
        "batch_size",
        "disc_batch_size",
        "eval_episodes",
        "trpo_cg_iters",
        "trpo_line_search_steps",
    )
    _nonnegative_ints: ClassVar[tuple[str, ...]] = (
        "disc_updates",
        "env_workers",
        "eval_every",
        "trpo_critic_epochs",
        "anchor_pretrain_epochs",
    )
    _unit: ClassVar[tuple[str, ...]] = ("gamma", "gae_lambda", "target_gamma", "reward_freeze_at")
    _positive: ClassVar[tuple[str, ...]] = (
        "lr",
        "disc_lr",
        "anchor_pretrain_lr",
        "clip_range",
        "max_grad_norm",
        "trpo_max_kl",
        "trpo_cg_damping",
    )
    _nonnegative: ClassVar[tuple[str, ...]] = (
        "ent_coef",
        "vf_coef",
        "ppo_bc_weight",
        "trpo_bc_weight",
        "obs_norm_epsilon",
        "obs_clip",
    )
    _ppo_loss_terms: ClassVar[tuple[str, ...]] = ("ppo_bc_weight",)
    """Weights of terms that only the PPO loss has (TRPO's step reads none of them): > 0 with
    `learner="trpo"` is refused."""
    _trpo_surrogate_terms: ClassVar[tuple[str, ...]] = ("trpo_bc_weight",)
    """Weights of terms that only TRPO's surrogate has: > 0 with `learner="ppo"` is refused."""

    def _value_problems(self, skip: set[str]) -> list[str]:
        """The range checks (after `ConfigDict`'s type checks); `skip`: fields of the
        wrong type, not range-checked."""
        problems: list[str] = []

        def check(name: str, ok: Callable[[Any], bool], what: str) -> None:
            v = getattr(self, name)
            if name not in skip and v is not None and not ok(v):
                problems.append(f"{name} must {what}, got {v!r}")

        for name, allowed in self._choices.items():
            check(name, lambda v, a=allowed: v in a, f"be one of {allowed}")  # type: ignore[misc]
        for name in self._positive_ints:
            check(name, lambda v: v > 0, "be a positive int")
        for name in self._nonnegative_ints:
            check(name, lambda v: v >= 0, "be an int >= 0")
        check("n_steps", lambda v: v > 0, "be a positive int or None")
        for name in self._unit:
            check(name, lambda v: 0.0 <= v <= 1.0, "lie in [0, 1]")
        for name in self._positive:
            check(name, lambda v: v > 0, "be > 0")
        for name in self._nonnegative:
            check(name, lambda v: v >= 0, "be >= 0")
        check("trpo_line_search_shrink", lambda v: 0.0 < v < 1.0, "lie in (0, 1)")
        check("disc_max_accuracy", lambda v: 0.5 <= v <= 1.0, "lie in [0.5, 1]")
        check("device", is_device_name, f"be one of {DEVICES}")
        check(
            "eval_episodes",
            lambda v: v <= EVAL_SEEDS_PER_RUN,
            f"be at most {EVAL_SEEDS_PER_RUN} (the evaluation seeds per base seed)",
        )
        if (
            not skip & {"env_workers", "n_envs"}
            and self.env_workers > 0
            and self.env_workers >= self.n_envs
        ):
            problems.append(
                f"env_workers must be below n_envs ({self.n_envs}: this process steps a "
                f"share too), got {self.env_workers}"
            )
        if (
            not skip & {"disc_input", "agent_pairs"}
            and self.disc_input == "state"
            and self.agent_pairs != "rollout"
        ):
            problems.append(
                f"disc_input 'state' needs agent_pairs 'rollout' (generated pairs differ from "
                f"the rollouts only in their actions), got {self.agent_pairs!r}"
            )
        if not skip & {"selection", "eval_every"} and (
            self.selection != "final" and self.eval_every == 0
        ):
            problems.append(f"selection={self.selection!r} needs eval_every > 0")
        terms = self._ppo_loss_terms
        if (
            not skip & {"learner", *terms}
            and self.learner == "trpo"
            and any(getattr(self, t) > 0 for t in terms)
        ):
            are, them = ("are terms", "them") if len(terms) > 1 else ("is a term", "it")
            problems.append(
                f"{' and '.join(terms)} {are} of the PPO loss; set {them} to 0 with learner='trpo'"
            )
        terms = self._trpo_surrogate_terms
        if (
            not skip & {"learner", *terms}
            and self.learner == "ppo"
            and any((getattr(self, t) or 0) > 0 for t in terms)
        ):
            are, them = ("are terms", "them") if len(terms) > 1 else ("is a term", "it")
            problems.append(
                f"{' and '.join(terms)} {are} of TRPO's surrogate; set {them} to 0 with "
                "learner='ppo' (PPO's is ppo_bc_weight)"
            )
        return problems

    @classmethod
    def from_dict(cls: type[C], values: Mapping[str, Any]) -> C:
        """A config from a mapping (e.g. a Hydra node); unknown keys raise `ValueError`.
        The retired `select_best: true` reads as `selection: oracle` (with a warning)."""
        values = dict(values)
        if "select_best" in values:
            old = values.pop("select_best")
            if old:
                warnings.warn(
                    "select_best=True chose the policy by the true success (an oracle); it is "
                    "now selection='oracle'",
                    DeprecationWarning,
                    stacklevel=2,
                )
                values.setdefault("selection", "oracle")
        return super().from_dict(values)


AGENT_SEED_LIMIT = 2**32
"""Agents' seeds lie in [0, 2**32): what every env's reset and NumPy's legacy seeding take."""


def check_agent_seed(seed: Any, *, eval_every: int = 0) -> int:
    """`seed` as an agent's seed: an int in [0, 2**32 - 1]; below 10,000 when the agent
    evaluates during training (`eval_every` > 0), whose curve seeds are 10,000 + seed
    (`dtail.eval.seeds.curve_base_seed`). Raises `ValueError` naming the range."""
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise ValueError(f"seed must be an int in [0, 2**32 - 1], got {seed!r}")
    seed = int(seed)
    if not 0 <= seed < AGENT_SEED_LIMIT:
        raise ValueError(f"seed must be an int in [0, 2**32 - 1], got {seed}")
    if eval_every and seed >= CURVE_BASE_SEED_OFFSET:
        raise ValueError(
            f"seed must be in [0, {CURVE_BASE_SEED_OFFSET - 1}] when the agent evaluates "
            f"during training (eval_every={eval_every}): those evaluations use the curve seeds "
            f"{CURVE_BASE_SEED_OFFSET} + seed; got seed={seed} (eval_every=0 allows seeds up to "
            "2**32 - 1)"
        )
    return seed


@dataclass
class Phase:
    """Progress of one training phase (e.g. "source", "adapt")."""

    env_steps: int = 0
    iterations: int = 0
    wall_time_s: float = 0.0
    task_iterations: list[int] = field(default_factory=lambda: [0, 0])
    """Iterations spent on each task (index 0: source, 1: target)."""


@dataclass
class Counters:
    iteration: int = 0
    phases: dict[str, Phase] = field(default_factory=lambda: {"source": Phase(), "adapt": Phase()})


class AdversarialAgent(PolicyPredictor):
    """Base class of the adversarial imitation agents (see the module docstring).

    Args:
        task: a dtail env name, ``{"name": ..., "physics": {...}}`` or a Gymnasium env.
        demos: expert demonstrations of the task.
        config: hyper-parameters (the agent's config class or a mapping); None: defaults.
        seed: seeds network initialization, action noise, sampling and env resets.
        tensorboard_log: folder for TensorBoard scalars (None: no logging).
        verbose: 0 silent, 1 progress bar.
    """

    config_class: ClassVar[type[AdversarialConfig]] = AdversarialConfig
    name: ClassVar[str] = "adversarial agent"
    """How the agent is named in messages and progress bars."""
    checkpoint_format: ClassVar[str] = "dtail.AdversarialAgent"
    checkpoint_versions: ClassVar[tuple[int, ...]] = (1,)
    allow_discrete: ClassVar[bool] = True
    """Whether Discrete action spaces are accepted (categorical policy, one-hot actions)."""
    phase_names: ClassVar[tuple[str, ...]] = ("source", "adapt")
    """The training phases the agent counts env steps, iterations and wall time of."""
    acting_tasks: ClassVar[tuple[int, ...] | None] = None
    """The indices of the tasks the policy is trained to act in (what
    `dtail.eval.saved` evaluates by default); None: every task."""

    def __init__(
        self,
        task: Any,
        demos: Demonstrations,
        *,
        config: AdversarialConfig | Mapping[str, Any] | None = None,
        seed: int,
        tensorboard_log: str | os.PathLike[str] | None = None,
        verbose: int = 1,
    ) -> None:
        if isinstance(config, Mapping):
            config = self.config_class.from_dict(config)
        if config is not None and not isinstance(config, self.config_class):
            raise TypeError(
                f"config must be a {self.config_class.__name__} or a mapping, "
                f"got {type(config).__name__}"
            )
        self.config: Any = config or self.config_class()
        self.seed = seed = check_agent_seed(seed, eval_every=self.config.eval_every)
        self.verbose = verbose
        self.tensorboard_log = None if tensorboard_log is None else str(tensorboard_log)
        self.logger = callbacks.TensorBoardLogger(self.tensorboard_log)
        c = self.config
        self.device = resolve_device(c.device)
        torch.manual_seed(seed)
        self._rng = np.random.default_rng(seed)
        self._remaining = 1.0  # the share of the phase still to go (set per iteration)
        self._reward_frozen = False  # `reward_freeze_at` reached in this phase (set per iteration)
        self.tasks = TaskSet(
            seed=seed,
            obs_norm_epsilon=c.obs_norm_epsilon,
            obs_clip=c.obs_clip,
            allow_discrete=self.allow_discrete,
        )
        self.tasks.add(task, demos)
        self.policy = Policy(
            n_obs=self.tasks.max_obs,
            n_act=self.tasks.max_act,
            embedding_dim=c.embedding_dim,
            embedding_hidden=c.embedding_hidden,
            generator_hidden=c.generator_hidden,
            critic_hidden=c.critic_hidden,
            activation=c.activation,
            log_std_init=c.log_std_init,
            task_heads=bool(getattr(c, "task_heads", False)),
            discrete=self.tasks.discrete,
        ).to(self.device)  # initialized on the CPU: the same weights on every device
        self.discriminators = Discriminators(
            self.tasks,
            inputs=c.disc_input,
            hidden=c.disc_hidden,
            activation=c.activation,
            lr=c.disc_lr,
            device=self.device,
        )
        self.discriminators.new()
        self.counters = Counters(phases={k: Phase() for k in self.phase_names})
        self.history: list[dict[str, Any]] = []
        self.best: dict[str, Any] | None = None
        self.bc_pretrained = False  # `anchor_pretrain_epochs`: done (once per agent)
        self._envs: dict[int, EnvPool] = {}
        self._replays: dict[int, ReplayBuffer] = {}
        self._reward_stats: dict[int, dict[str, Any]] = {}
        self._build_optimizers()

    # -- tasks and networks ---------------------------------------------------------------

    @property
    def slots(self) -> list[TaskSlot]:
        return self.tasks.slots

    @property
    def source(self) -> TaskSlot:
        """The first task's slot."""
        return self.tasks[0]

    @property
    def max_obs(self) -> int:
        return self.tasks.max_obs

    @property
    def max_act(self) -> int:
        return self.tasks.max_act

    @property
    def env_steps(self) -> int:
        """Env steps of every phase so far."""
        return sum(p.env_steps for p in self.counters.phases.values())

    def _build_optimizers(self) -> None:
        c = self.config
        params = (
            self.policy.ordered_parameters()
            if c.learner == "ppo"
            else list(self.policy.critic.parameters())
        )
        self.policy_optimizer = adam(params, lr=c.lr)
        self.discriminators.build_optimizers()

    def _add_task(self, task: Any, demos: Demonstrations) -> TaskSlot:
        """Adds a task, widening the networks (new inputs zero-weighted, so the known tasks'
        behaviour is unchanged) when the padded sizes grow."""
        old_obs, old_act = self.tasks.max_obs, self.tasks.max_act
        slot = self.tasks.add(task, demos)
        self.policy.grow(old_obs, old_act, self.tasks.max_obs, self.tasks.max_act)
        self.discriminators.grow(old_obs, old_act)
        self.discriminators.new()
        self._build_optimizers()
        return slot

    def _acting_tasks(self) -> list[int]:
        """The tasks the policy acts in (here all of them): what the curve evaluation runs
        and whose demonstrations `selection: demo_loss` compares the policy with."""
        return [s.index for s in self.tasks]

    def _task_index(self, task: Any) -> int:
        return self.tasks.index(task)

    # -- acting ---------------------------------------------------------------------------

    def _encode(self, raw: np.ndarray, c: int) -> np.ndarray:
        return self.tasks.encode(raw, c)

    # -- one iteration --------------------------------------------------------------------

    def _env_pool(self, c: int) -> EnvPool:
        if c not in self._envs:
            ref = self.tasks[c].ref
            self._envs[c] = make_env_pool(
                functools.partial(ref.make, seed=None),
                self.config.n_envs,
                workers=self.config.env_workers,
                name=ref.name,
            )
        return self._envs[c]

    def _agent_replay(self, c: int, rollout_size: int) -> ReplayBuffer:
        """The task's ring buffer of recent agent transitions (for D's negatives)."""
        capacity = max(1, self.config.disc_replay_rollouts) * rollout_size
        buf = self._replays.get(c)
        if (
            buf is None
            or buf.capacity != capacity
            or buf.obs_dim != self.max_obs
            or buf.act_dim != self.max_act
        ):
            buf = ReplayBuffer(capacity, self.max_obs, self.max_act, seed=self.seed * 7 + 3 + c)
            self._replays[c] = buf
        return buf

    def _reset_seeds(self) -> list[int]:
        """Training reset seeds: below 1_000_000, so disjoint from evaluation seeds."""
        base = (self.seed * 100_003 + self.counters.iteration * self.config.n_envs) % 900_000
        return [base + e for e in range(self.config.n_envs)]

    def _gamma(self, c: int) -> float:
        """The discount of task c's iterations."""
        cfg = self.config
        return cfg.gamma if c == 0 or cfg.target_gamma is None else cfg.target_gamma

    def _iterate(self, c: int, phase: str) -> dict[str, float]:
        """One iteration on task c (the algorithm box of the module docstring)."""
        ro = self._roll_out(c)
        stats = {"disc/frozen": 1.0} if self._reward_frozen else self._update_discriminator(c, ro)
        rew = self._learned_reward(c, ro)
        adv, ret = self._advantages(c, ro, rew)
        learner = self._update_policy(c, ro, adv, ret, phase)
        aux = self._auxiliary_update(c, phase, ro)
        stats.update(
            {
                "reward/mean_learned": float(np.mean(rew)),
                f"{self.config.learner}/policy_loss": learner.policy_loss,
                f"{self.config.learner}/value_loss": learner.value_loss,
                f"{self.config.learner}/entropy": learner.entropy,
                f"{self.config.learner}/approx_kl": learner.approx_kl,
                f"{self.config.learner}/clip_fraction": learner.clip_fraction,
                **{f"{self.config.learner}/{k}": v for k, v in learner.extra.items()},
                **aux,
            }
        )
        if ro.episode_returns:  # logged only: the learner never sees these
            stats["rollout/true_return"] = float(np.mean(ro.episode_returns))
            stats["rollout/success"] = float(np.mean(ro.episode_successes))
        self.counters.iteration += 1
        p = self.counters.phases[phase]
        p.env_steps += ro.n_transitions
        p.iterations += 1
        p.task_iterations[c] += 1
        return stats

    def _roll_out(self, c: int) -> Rollout:
        """1. π in task c's envs; the rollout also goes into D's replay of agent pairs."""
        pool = self._env_pool(c)
        n_steps = self.config.n_steps or self.tasks[c].horizon
        policy = self.policy
        if len(pool.bounds) > 1 and policy.log_std.device.type != "cpu":
            policy = copy.deepcopy(policy).cpu()  # the workers run the forward on the CPU
        ro = collect_rollout(
            pool,
            self._actor(c, policy),
            reset_seeds=self._reset_seeds(),
            n_steps=n_steps,
            noise=self.policy.noise(self._rng, (n_steps, pool.n)),
        )
        x, a = ro.flat("inputs"), ro.flat("actions")
        replay = self._agent_replay(c, len(x))
        replay.add(x, a, 0.0, x, 0.0, episode=self.counters.iteration, t=ro.flat("steps"), task=c)
        return ro

    def _actor(self, c: int, policy: Policy) -> Actor:
        """`policy` on task c as a rollout runs it (picklable, for the env workers)."""
        return Actor(
            encode=self.tasks.encoder(c),
            act=functools.partial(policy.act_with, c=c, mask=self.tasks.masks[c]),
            value=functools.partial(policy.value, c=c),
            to_env_action=self.tasks[c].env_action_map(),
        )

    def _update_discriminator(self, c: int, ro: Rollout) -> dict[str, float]:
        """2. D_c: expert pairs vs agent pairs (recent rollouts and/or generated pairs)."""
        cfg = self.config
        demos = self.tasks[c].buffer
        assert demos is not None
        replay = self._replays[c]
        disc = self.discriminators
        stats: dict[str, float] = {}
        for _ in range(cfg.disc_updates):
            e = demos.sample(cfg.disc_batch_size)
            expert_in = disc.inputs(e.obs, e.act, c)
            parts = []
            if cfg.agent_pairs in ("rollout", "both"):
                r = replay.sample(cfg.disc_batch_size)
                parts.append(disc.inputs(r.obs, r.act, c))
            if cfg.agent_pairs in ("generated", "both"):
                g = demos.sample(cfg.disc_batch_size)
                gen = self.policy.deterministic_actions(g.obs, c, self.tasks.masks[c])
                parts.append(disc.inputs(g.obs, gen, c))
            stats = disc.step(
                c,
                expert_in,
                np.concatenate(parts),
                max_grad_norm=cfg.max_grad_norm,
                grad_penalty=cfg.disc_grad_penalty,
                max_accuracy=cfg.disc_max_accuracy,
            )
        return stats

    def _learned_reward(self, c: int, ro: Rollout) -> np.ndarray:
        """3. r = softplus(ℓ) (or ℓ) of the rollout's pairs, `(n_steps, n_envs)`; truncated
        episodes get γ·V(final state) added."""
        x, a = ro.flat("inputs"), ro.flat("actions")
        disc = self.discriminators
        rew = disc.reward(disc.inputs(x, a, c), c, self.config.reward_kind)
        return self._shaped(c, rew.reshape(ro.inputs.shape[:2]), ro)

    def _shaped(
        self,
        c: int,
        rew: np.ndarray,
        ro: Rollout,
        *,
        absorbing_reward: float | np.ndarray | None = None,
    ) -> np.ndarray:
        """The end of step 3 for task c's learned rewards `(n_steps, n_envs)`: normalized
        (`normalize_reward`), each terminal step given the absorbing state's value when
        `absorbing_reward` is given (`with_absorbing`, in the normalized units), and γ·V of
        the final state added where an episode was truncated."""
        scale = 1.0
        if self.config.normalize_reward:
            rew = self._normalized(c, rew, ro.episode_starts)
            scale = float(1.0 / np.sqrt(self._reward_stats[c]["var"] + 1e-8))
        gamma = self._gamma(c)
        if absorbing_reward is not None:
            rew = with_absorbing(rew, ro, absorbing_reward, gamma=gamma, scale=scale)
        return rew + gamma * ro.truncated_value

    def _normalized(self, c: int, rew: np.ndarray, starts: np.ndarray) -> np.ndarray:
        """`rew` over the running std of the discounted return of task c's envs."""
        st = self._reward_stats.setdefault(
            c, {"count": 1e-4, "mean": 0.0, "var": 1.0, "ret": np.zeros(rew.shape[1])}
        )
        gamma, ret = self._gamma(c), st["ret"]
        rets = np.empty_like(rew, dtype=np.float64)
        for t in range(len(rew)):
            ret = ret * gamma * (1.0 - starts[t]) + rew[t]
            rets[t] = ret
        st["ret"] = ret
        n, delta = rets.size, float(rets.mean()) - st["mean"]
        total = st["count"] + n
        m2 = st["var"] * st["count"] + float(rets.var()) * n + delta**2 * st["count"] * n / total
        st["mean"] += delta * n / total
        st["var"], st["count"] = m2 / total, total
        return (rew / np.sqrt(st["var"] + 1e-8)).astype(np.float32)

    def _advantages(self, c: int, ro: Rollout, rew: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """4. GAE advantages and returns (Rust)."""
        return gae(
            rew,
            ro.values,
            ro.episode_starts,
            self.policy.value(ro.last_inputs, c),
            ro.last_done,
            gamma=self._gamma(c),
            gae_lambda=self.config.gae_lambda,
        )

    def _update_policy(
        self, c: int, ro: Rollout, adv: np.ndarray, ret: np.ndarray, phase: str
    ) -> PPOStats:
        """5. PPO (with the subclass's extra minibatch terms) or TRPO."""
        cfg = self.config
        mask = self.tasks.masks[c]
        x = ro.flat("inputs")
        dev = self.device
        batch = {
            "inputs": tensor(x, dev),
            "critic_inputs": tensor(self.policy.critic_inputs(x, c), dev),
            "actions": tensor(ro.flat("actions"), dev),
            "old_log_probs": tensor(ro.flat("log_probs"), dev),
            "advantages": tensor(adv.reshape(-1), dev),
            "returns": tensor(ret.reshape(-1), dev),
        }
        if cfg.learner == "trpo":
            pol = self.policy
            return trpo_update(
                distribution=lambda xs: pol.distribution(xs, c, mask),
                log_prob=lambda d, a: pol.log_prob(d, a, mask),
                kl=lambda d0, d1: pol.kl(d0, d1, mask),
                entropy=lambda d: pol.entropy(d, mask, len(x)),
                actor_parameters=self._trpo_actor_parameters(c, phase),
                value=lambda xc: pol.critic(xc).reshape(-1),
                critic_parameters=list(pol.critic.parameters()),
                critic_optimizer=self.policy_optimizer,
                rng=self._rng,
                max_kl=cfg.trpo_max_kl * self._step_scale,
                cg_iters=cfg.trpo_cg_iters,
                cg_damping=cfg.trpo_cg_damping,
                line_search_shrink=cfg.trpo_line_search_shrink,
                line_search_steps=cfg.trpo_line_search_steps,
                critic_epochs=cfg.trpo_critic_epochs,
                batch_size=cfg.batch_size,
                max_grad_norm=cfg.max_grad_norm,
                demo_objective=self._trpo_demo_objective(c, phase),
                ent_coef=cfg.ent_coef,
                retention_kl=self._retention_kl(c, phase),
                **batch,
            )
        return ppo_update(
            evaluate=self.policy.evaluator(c, mask),
            parameters=self.policy.ordered_parameters(),
            optimizer=self.policy_optimizer,
            rng=self._rng,
            n_epochs=cfg.n_epochs,
            batch_size=cfg.batch_size,
            clip_range=cfg.clip_range,
            ent_coef=cfg.ent_coef,
            vf_coef=cfg.vf_coef,
            max_grad_norm=cfg.max_grad_norm,
            target_kl=cfg.target_kl,
            extra_loss=self._extra_policy_loss(c, phase),
            **batch,
        )

    def _trpo_demo_objective(self, c: int, phase: str) -> Callable[[], torch.Tensor] | None:
        """`trpo_bc_weight`'s term for this TRPO step, in `trpo_bc_form`: w · mean log π(a | s)
        or −w · mean ‖μ(s) − a‖² on one draw of `TRPO_BC_ROWS` of task c's BC rows, fixed for
        the step (its line search compares like with like)."""
        cfg = self.config
        w = self._trpo_bc_weight(c, phase) * schedule_factor(self._remaining, cfg.trpo_bc_schedule)
        return self._demo_term(c, w)

    def _demo_term(self, c: int, w: float) -> Callable[[], torch.Tensor] | None:
        """w · task c's demonstration term in `trpo_bc_form` on one draw of `TRPO_BC_ROWS` of
        its BC rows (None when w is 0 or it has none)."""
        cfg = self.config
        rows = self._bc_buffer(c)
        if w == 0 or rows is None:
            return None
        d = rows.sample(TRPO_BC_ROWS)
        x, act = tensor(d.obs, self.device), tensor(d.act, self.device)
        mask, pol = self.tasks.masks[c], self.policy
        if cfg.trpo_bc_form == "mse" and not self.tasks.discrete:
            return lambda: -w * self._bc_term(pol.head(c)(pol.embedding(x)), d.act, c)
        return lambda: w * pol.log_prob(pol.distribution(x, c, mask), act, mask).mean()

    def _trpo_actor_parameters(self, c: int, phase: str) -> list[torch.nn.Parameter]:
        """What task c's TRPO step moves in `phase`: the whole actor here (an agent may hold
        some of it)."""
        return self.policy.actor_parameters()

    def _retention_kl(self, c: int, phase: str) -> Callable[[], torch.Tensor] | None:
        """A KL on other tasks' states that bounds task c's TRPO step with its rollout's
        (`trpo_update`'s `retention_kl`): none here."""
        return None

    def _trpo_bc_weight(self, c: int, phase: str) -> float:
        """The weight of TRPO's demonstration term on task c's steps in `phase`:
        `trpo_bc_weight` here (an agent may weigh its phases' tasks apart)."""
        return self.config.trpo_bc_weight

    def _extra_policy_loss(self, c: int, phase: str) -> Callable[[], torch.Tensor] | None:
        """Terms added to every PPO minibatch loss: the BC anchor `ppo_bc_weight` here;
        subclasses add theirs."""
        cfg = self.config
        if cfg.ppo_bc_weight == 0:
            return None
        return lambda: cfg.ppo_bc_weight * self._bc_loss(c)

    def _bc_loss(self, c: int) -> torch.Tensor:
        """BC on a minibatch of task c's demonstrations: mean ‖G(E(s)) − a‖² over the real
        action dimensions (Box), or the demonstrations' negative log-likelihood (Discrete)."""
        demos = self._bc_buffer(c)
        assert demos is not None
        d = demos.sample(self.config.batch_size)
        x = tensor(d.obs, self.device)
        if self.tasks.discrete:
            dist = self.policy.distribution(x, c, self.tasks.masks[c])
            act = tensor(d.act, self.device)
            return -self.policy.log_prob(dist, act, self.tasks.masks[c]).mean()
        return self._bc_term(self.policy.head(c)(self.policy.embedding(x)), d.act, c)

    def _pretrain_bc(self, c: int) -> None:
        """`anchor_pretrain_epochs` of BC (`_bc_loss`) on task c's rows, for E and G_c only,
        with their own Adam: once, before the agent's first iteration."""
        cfg = self.config
        rows = self._bc_buffer(c)
        if self.bc_pretrained or cfg.anchor_pretrain_epochs == 0 or rows is None:
            return
        params = [*self.policy.embedding.parameters(), *self.policy.head(c).parameters()]
        opt = torch.optim.Adam(params, lr=cfg.anchor_pretrain_lr)
        steps = max(1, len(rows) // cfg.batch_size) * cfg.anchor_pretrain_epochs
        for step in range(steps):
            schedule_lr(
                opt, cfg.anchor_pretrain_lr, 1.0 - step / steps, cfg.anchor_pretrain_lr_schedule
            )
            loss = self._bc_loss(c)
            opt.zero_grad()
            loss.backward()
            opt.step()
        self.bc_pretrained = True

    def _bc_buffer(self, c: int) -> ReplayBuffer | None:
        """The rows `_bc_loss` clones for task c: its demonstrations (an agent may say others)."""
        return self.tasks[c].buffer

    def _bc_term(self, actions: torch.Tensor, demo_actions: np.ndarray, c: int) -> torch.Tensor:
        """mean ‖a − a_demo‖² over task c's real action dimensions."""
        mask = self.tasks.masks[c].to(actions.device)
        demo = tensor(demo_actions, actions.device)
        return ((actions - demo).pow(2) * mask).sum(1).mean()

    def _auxiliary_update(self, c: int, phase: str, ro: Rollout) -> dict[str, float]:
        """6. The agent's own update after the policy's, given the iteration's rollout
        (nothing here)."""
        return {}

    # -- training loops -------------------------------------------------------------------

    @staticmethod
    def _check_steps(total_timesteps: int, checkpoint_every: int = 1) -> None:
        """Refuses a non-positive or non-integral `total_timesteps` or `checkpoint_every`
        (before any work)."""
        for name, v in (
            ("total_timesteps", total_timesteps),
            ("checkpoint_every", checkpoint_every),
        ):
            if isinstance(v, bool) or not isinstance(v, numbers.Integral) or v <= 0:
                raise ValueError(f"{name} must be a positive int, got {v!r}")

    def _loop(
        self: A,
        phase: str,
        total: int,
        pick: Callable[[], int],
        checkpoint_path: str | os.PathLike[str] | None,
        checkpoint_every: int,
        callback: Callable[[A, dict[str, float]], bool | None] | None,
    ) -> A:
        """Iterates until `phase` has `total` env steps: `pick()` names each iteration's
        task; evaluation, selection, logging, checkpoints and the callback follow."""
        self._check_steps(total, checkpoint_every)
        p = self.counters.phases[phase]
        bar = None
        if self.verbose:
            from tqdm.auto import tqdm

            bar = tqdm(
                total=total,
                initial=min(p.env_steps, total),
                unit="step",
                desc=f"{self.name} {phase}",
                dynamic_ncols=True,
            )
        try:
            while p.env_steps < total:
                t0 = time.perf_counter()
                before = p.env_steps
                self._set_learning_rates(1.0 - p.env_steps / total, phase)
                self._reward_frozen = p.env_steps >= self.config.reward_freeze_at * total
                c = pick()
                self._pretrain_bc(c)  # once per agent (a no-op after)
                stats = self._iterate(c, phase)
                stats["task"] = c
                if self.config.eval_every and p.iterations % self.config.eval_every == 0:
                    callbacks.evaluate_tasks(self, phase)
                    callbacks.track_best(self, phase)
                p.wall_time_s += time.perf_counter() - t0
                self.logger.scalars(
                    f"{phase}/{self.tasks[c].ref.name}",
                    {k: v for k, v in stats.items() if k != "task"},
                    self.env_steps,
                )
                if bar is not None:
                    bar.update(min(p.env_steps, total) - min(before, total))
                    if "rollout/success" in stats:
                        bar.set_postfix(
                            task=self.tasks[c].ref.name, success=f"{stats['rollout/success']:.2f}"
                        )
                if checkpoint_path is not None and p.iterations % checkpoint_every == 0:
                    self.save(checkpoint_path)
                if callback is not None and callback(self, stats) is False:
                    break
        finally:
            if bar is not None:
                bar.close()
        best = self.best if self.config.selection != "final" else None
        if (
            p.env_steps >= total
            and best
            and best.get("phase") == phase
            and not best.get("restored")
        ):
            self.policy.load_snapshot(best["policy"])
            best["restored"] = True
        if checkpoint_path is not None:
            self.save(checkpoint_path)
        return self

    def _optimizers(self, phase: str) -> list[tuple[torch.optim.Optimizer, float]]:
        """(optimizer, base learning rate) pairs that the lr schedule scales."""
        cfg = self.config
        return [
            (self.policy_optimizer, cfg.lr),
            *((o, cfg.disc_lr) for o in self.discriminators.optimizers),
        ]

    @property
    def _step_scale(self) -> float:
        """`lr_schedule`'s factor of TRPO's KL bound at this point of the phase."""
        return schedule_factor(self._remaining, self.config.lr_schedule)

    def _set_learning_rates(self, remaining: float, phase: str) -> None:
        """Scales every step size for the fraction `remaining` of the phase (`lr_schedule`):
        the optimizers' rates and `_step_scale`, the factor of TRPO's KL bound."""
        self._remaining = remaining
        for opt, base in self._optimizers(phase):
            schedule_lr(opt, base, remaining, self.config.lr_schedule)

    # -- checkpoints ----------------------------------------------------------------------

    def state_dict(self) -> dict[str, Any]:
        """Everything a resumed run needs: networks, optimizers, normalizers (rebuilt from
        the stored demonstrations), RNG states, counters, history, the agent's own state."""
        tasks = [
            {
                "ref": s.ref.to_dict(),
                "demos": None if s.demos is None else demos_bytes(s.demos),
                "buffer_rng": s.buffer.get_rng_state() if s.buffer else None,
            }
            for s in self.tasks
        ]
        pol = self.policy
        return {
            "format": self.checkpoint_format,
            "format_version": self.checkpoint_versions[-1],
            "config": self.config.to_dict(),
            "seed": self.seed,
            "tasks": tasks,
            "embedding": pol.embedding.state_dict(),
            "generators": pol.generators.state_dict(),
            "log_std": pol.log_std.detach().clone(),
            "critic": pol.critic.state_dict(),
            **self.discriminators.state_dict(),
            "policy_optimizer": self.policy_optimizer.state_dict(),
            "rng": self._rng.bit_generator.state,
            "torch_rng": torch.get_rng_state(),
            "counters": {
                "iteration": self.counters.iteration,
                "phases": {k: asdict(v) for k, v in self.counters.phases.items()},
            },
            "history": list(self.history),
            "agent_replays": {c: buffer_bytes(b) for c, b in self._replays.items()},
            "best": self.best,
            "reward_stats": self._reward_stats,
            "bc_pretrained": self.bc_pretrained,
            **self._extra_state(),
        }

    def _extra_state(self) -> dict[str, Any]:
        """The subclass's own entries of the checkpoint."""
        return {}

    def _load_extra_state(self, state: Mapping[str, Any]) -> None:
        """Restores what `_extra_state` wrote."""

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Writes a checkpoint to `path` atomically (temporary file + rename)."""
        return write_checkpoint(path, self.state_dict())

    @classmethod
    def load(
        cls: type[A],
        path: str | os.PathLike[str],
        *,
        config: AdversarialConfig | Mapping[str, Any] | None = None,
        tensorboard_log: str | os.PathLike[str] | None = None,
        verbose: int = 1,
        device: str | None = None,
    ) -> A:
        """Restores a checkpoint written by `save`. If `config` is given it must equal the
        checkpoint's (a checkpoint from another configuration raises `ValueError`); a
        checkpoint of another agent type raises `ValueError` naming it. The device is not
        part of that comparison: the agent runs on `device` if given, else on the given
        config's, else on the saved one's (a checkpoint trained on a GPU loads on a CPU).

        Nothing in the file is executed (`read_checkpoint`: weights-only unpickling after
        the checksum); a damaged, foreign or incomplete file (a missing or ill-typed key,
        a tensor of the wrong shape, damaged demonstrations or buffers inside) raises
        `ValueError` naming `path` and the key, and leaves no agent and no changed global
        RNG state behind. A missing file raises `FileNotFoundError`."""
        state = read_checkpoint(
            path, fmt=cls.checkpoint_format, versions=cls.checkpoint_versions, what=cls.name
        )
        what = cls.name
        require_keys(state, cls._checkpoint_keys(), path=path, what=what)
        with restoring(path, what):
            saved = cls.config_class.from_dict(state["config"])
        if config is not None:
            want = cls.config_class.from_dict(config) if isinstance(config, Mapping) else config
            diff = {
                k: (v, w)
                for k, v in saved.to_dict().items()
                if (w := want.to_dict()[k]) != v and k != "device"
            }
            if diff:
                raise ValueError(
                    f"{path} is a checkpoint of another configuration: {diff} (saved, given)"
                )
            saved = replace(saved, device=want.device)
        if device is not None:
            saved = replace(saved, device=device)
        with restoring(path, what):
            demos = [
                None
                if t["demos"] is None  # an ENV_ONLY task (a constructor given None refuses it)
                else demos_from_bytes(
                    t["demos"], source=f"{str(path)!r} (demonstrations of task {i})"
                )
                for i, t in enumerate(state["tasks"])
            ]
            replays = {
                int(c): buffer_from_bytes(b, source=f"{str(path)!r} (replay buffer of task {c})")
                for c, b in state["agent_replays"].items()
            }
        torch_rng = torch.get_rng_state()
        agent: A | None = None
        try:
            with restoring(path, what):
                agent = cls._construct(
                    state, demos[0], config=saved, tensorboard_log=tensorboard_log, verbose=verbose
                )
                agent._restore(state, demos, replays)
        except BaseException:
            torch.set_rng_state(torch_rng)  # a failed load leaves no global state behind
            if agent is not None:
                agent.close()
            raise
        return agent

    @classmethod
    def _construct(
        cls: type[A],
        state: Mapping[str, Any],
        demos: Demonstrations | None,
        *,
        config: AdversarialConfig,
        tensorboard_log: str | os.PathLike[str] | None,
        verbose: int,
    ) -> A:
        """The fresh agent `load` restores a checkpoint into (a subclass with other
        constructor arguments overrides it)."""
        return cls(
            state["tasks"][0]["ref"],
            demos,  # type: ignore[arg-type]  # None: refused by the constructor
            config=config,
            seed=state["seed"],
            tensorboard_log=tensorboard_log,
            verbose=verbose,
        )

    @classmethod
    def _checkpoint_keys(cls) -> dict[str, type | tuple[type, ...]]:
        """The top-level entries a checkpoint of this agent must hold, with their types."""
        return {
            "config": dict,
            "seed": int,
            "tasks": list,
            "embedding": dict,
            "log_std": torch.Tensor,
            "critic": dict,
            "discriminators": list,
            "disc_optimizers": list,
            "policy_optimizer": dict,
            "rng": dict,
            "torch_rng": torch.Tensor,
            "counters": dict,
            "history": list,
            "agent_replays": dict,
        }

    def _restore(
        self,
        state: Mapping[str, Any],
        demos: list[Demonstrations],
        replays: dict[int, ReplayBuffer],
    ) -> None:
        """Puts a checkpoint's state into this freshly built agent (`load`)."""
        agent = self
        for t, d in zip(state["tasks"][1:], demos[1:], strict=True):
            agent._add_task(t["ref"], d)
        pol = agent.policy
        pol.embedding.load_state_dict(state["embedding"])
        if "generators" in state:
            pol.generators.load_state_dict(state["generators"])
        else:  # DTAIL-GAN checkpoints written before per-task generators existed
            pol.generators[0].load_state_dict(state["generator"])
        if state["log_std"].shape != pol.log_std.shape:
            raise ValueError(
                f"'log_std' has shape {tuple(state['log_std'].shape)}, "
                f"expected {tuple(pol.log_std.shape)}"
            )
        with torch.no_grad():
            pol.log_std.copy_(state["log_std"])
        pol.critic.load_state_dict(state["critic"])
        agent.discriminators.load_state_dict(dict(state))
        agent.policy_optimizer.load_state_dict(state["policy_optimizer"])
        for s, t in zip(agent.tasks, state["tasks"], strict=True):
            if t["buffer_rng"] is not None and s.buffer is not None:
                s.buffer.set_rng_state(t["buffer_rng"])
        agent._rng.bit_generator.state = state["rng"]
        agent.counters.iteration = int(state["counters"]["iteration"])
        agent.counters.phases = {k: Phase(**v) for k, v in state["counters"]["phases"].items()}
        agent.history = list(state["history"])
        agent._replays = replays
        agent.best = state.get("best")
        # DAIL-GAN checkpoints of session 12 kept the flag as "anchor_pretrained"
        agent.bc_pretrained = bool(state.get("bc_pretrained", state.get("anchor_pretrained")))
        agent._reward_stats = {int(k): dict(v) for k, v in state.get("reward_stats", {}).items()}
        agent._load_extra_state(state)
        torch.set_rng_state(state["torch_rng"])

    def close(self) -> None:
        """Closes the agent's envs and TensorBoard writer."""
        for pool in self._envs.values():
            pool.close()
        self._envs.clear()
        self.logger.close()

    def __repr__(self) -> str:
        tasks = " → ".join(s.ref.name for s in self.tasks)
        steps = {k: v.env_steps for k, v in self.counters.phases.items() if v.env_steps}
        return f"{type(self).__name__}({tasks}, env_steps={steps})"
