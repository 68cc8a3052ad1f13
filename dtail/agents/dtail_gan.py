"""DTAIL-GAN: a task embedding, an adversarial imitation learner, and repetition-based
adaptation that reviews the source task while it learns the target task (DESIGN.md §4.1).

Networks: the task embedding E: s → z ∈ R^64, the action generator G: z → a (the mean of
the policy π(a|s) = N(G(E(s)), σ) with a learned σ), a critic V(s, task) for PPO, and one
discriminator D per task on actions (the thesis) or state–action pairs. Tasks of different
sizes share the networks through zero-padding; a task's extra action outputs are masked.

Each iteration on a task c:
  1. roll π out in c's envs;
  2. update D_c: expert demo pairs vs agent pairs (rollout and/or generated (ŝ, G(E(ŝ))));
  3. reward the rollout with softplus(ℓ) (never the env's reward), compute advantages with
     the Rust GAE, PPO-update E, G, σ and the critic;
  4. on demo batches: contrastive positives (E(ŝ), sg E(ŝ + ε)) and, while adapting,
     negatives (E(ŝ_c), sg E(ŝ_other)); the generator's adversarial loss BCE(ℓ(ŝ, G(E(ŝ))), 1)
     and an optional BC term.
`train` runs these iterations on the source task; `adapt` asks a repetition schedule, at
every iteration, whether to review the source task or learn the target task.
"""

from __future__ import annotations

import copy
import math
import os
import tempfile
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from dtail import losses, rewards
from dtail._io import atomic_write
from dtail.adaptation.schedules import Schedule
from dtail.agents._adversarial import (
    build_mlp,
    collect_rollout,
    discriminator_step,
    grow_linear_out,
    ppo_update,
    remap_linear_inputs,
)
from dtail.agents._tasks import TaskSlot, as_task_ref
from dtail.data import Demonstrations, ReplayBuffer, RunningMeanStd, load_demos, save_demos
from dtail.features import FeatureLayout, TaskSpec, build_inputs, mlp_forward
from dtail.rl import gae

__all__ = ["DTAILGAN", "DTAILGANConfig"]

_LOG_2PI = math.log(2 * math.pi)
_FORMAT = "dtail.DTAILGAN"
_FORMAT_VERSION = 1


@dataclass
class DTAILGANConfig:
    """Hyper-parameters of DTAIL-GAN (defaults: DESIGN.md §4.1 where the thesis fixes them)."""

    embedding_dim: int = 64
    """Size of the task embedding z."""
    embedding_hidden: tuple[int, ...] = (64, 64)
    """Hidden layers of E."""
    generator_hidden: tuple[int, ...] = (64,)
    """Hidden layers of G."""
    critic_hidden: tuple[int, ...] = (64, 64)
    """Hidden layers of the critic V(s, task)."""
    disc_hidden: tuple[int, ...] = (64, 64)
    """Hidden layers of each discriminator."""
    activation: str = "tanh"
    """Hidden activation of every network: tanh or relu."""
    disc_input: str = "state_action"
    """What D sees: "action" (the thesis) or "state_action" (see docs/results.md)."""
    agent_pairs: str = "rollout"
    """D's negatives: "rollout" (s, a), "generated" (ŝ, G(E(ŝ))) or "both"."""
    lr: float = 3e-4
    """Adam learning rate of E, G, σ and the critic (thesis: 1e-4)."""
    disc_lr: float = 3e-4
    """Adam learning rate of the discriminators."""
    adapt_disc_lr: float | None = None
    """The discriminators' learning rate during adaptation (None: disc_lr). The target's D
    starts from scratch with fewer iterations than the source's had."""
    lr_schedule: str = "constant"
    """"constant", or "linear": every learning rate decays linearly to 0 over each phase."""
    select_best: bool = False
    """At the end of each phase, restore the policy that scored best in the training-time
    evaluations (held-out curve seeds, never the final evaluation's; score: mean success
    over the tasks evaluated). Needs eval_every > 0."""
    n_envs: int = 8
    """Parallel envs per task."""
    n_steps: int | None = None
    """Steps per env per iteration; None: the task's horizon (one episode length)."""
    gamma: float = 0.99
    """Discount of the learned reward."""
    target_gamma: float | None = None
    """Discount of the target task's iterations (None: gamma); tasks may need their own."""
    gae_lambda: float = 0.95
    """GAE λ."""
    n_epochs: int = 10
    """PPO epochs per iteration."""
    batch_size: int = 256
    """PPO minibatch size."""
    clip_range: float = 0.2
    """PPO clipping ε."""
    ent_coef: float = 0.0
    """Entropy bonus weight."""
    vf_coef: float = 0.5
    """Value loss weight."""
    max_grad_norm: float = 0.5
    """Gradient-norm clip of every update."""
    target_kl: float | None = 0.02
    """Stop PPO epochs early past 1.5 × this KL (None: never)."""
    log_std_init: float = -0.5
    """Initial log σ of the policy."""
    disc_updates: int = 2
    """Discriminator steps per iteration."""
    disc_replay_rollouts: int = 4
    """D's agent samples come from the last this-many rollouts of the task (a Rust ring
    buffer), which keeps D from overfitting the current policy."""
    disc_grad_penalty: float = 1.0
    """Weight of the gradient penalty ‖∇ℓ‖² on expert inputs (R1), which smooths the reward."""
    disc_batch_size: int = 512
    """Expert and agent samples per discriminator step."""
    reward_kind: str = "gail"
    """Learner reward: "gail" softplus(ℓ) or "airl" ℓ."""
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
    """Weight of an optional behaviour-cloning loss on demo pairs in step 4."""
    ppo_bc_weight: float = 0.0
    """Weight of a behaviour-cloning term w · mean ‖G(E(s)) − a‖² on a minibatch of the
    current task's demonstration pairs, added to every PPO minibatch loss: an anchor to the
    expert's actions that damps the adversarial oscillation (0: off, the thesis' algorithm)."""
    distill_weight: float = 0.0
    """Source retention during adaptation: weight of a distillation term added to every PPO
    minibatch loss and every step-4 minibatch of the adaptation phase (target iterations and
    reviews alike), w · mean ‖G(E(x)) − G₀(E₀(x))‖² where E₀, G₀ are the actor frozen when
    adaptation began and x are source states — the demonstration states and the agent's own
    last source rollouts — with the contrastive positives' noise σ_aug added (0: off, the
    thesis' algorithm)."""
    distill_batch_size: int = 256
    """Source states per PPO minibatch for the distillation term."""
    task_heads: bool = False
    """One generator G per task (a new task's G starts as a copy of the source's) on the
    shared embedding E, instead of one G for all tasks (the thesis)."""
    aux_steps: int = 4
    """Minibatches of step 4 (contrastive / generator / BC) per iteration."""
    aux_batch_size: int = 256
    """Demo states per minibatch of step 4."""
    obs_norm_epsilon: float = 1e-4
    """Added to the demos' state variance before normalizing."""
    obs_clip: float = 10.0
    """Normalized states are clipped to ±obs_clip."""
    eval_every: int = 5
    """Evaluate every task seen so far every this many iterations (0: never)."""
    eval_episodes: int = 10
    """Episodes per task of each evaluation during training (held-out seeds)."""

    def __post_init__(self) -> None:
        for name in ("embedding_hidden", "generator_hidden", "critic_hidden", "disc_hidden"):
            setattr(self, name, tuple(int(v) for v in getattr(self, name)))
        choices = {
            "disc_input": ("action", "state_action"),
            "agent_pairs": ("rollout", "generated", "both"),
            "reward_kind": ("gail", "airl"),
            "lr_schedule": ("constant", "linear"),
            "activation": ("tanh", "relu"),
        }
        for name, allowed in choices.items():
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name} must be one of {allowed}, got {getattr(self, name)!r}")
        positive = (
            "embedding_dim",
            "n_envs",
            "n_epochs",
            "batch_size",
            "disc_batch_size",
            "aux_batch_size",
            "distill_batch_size",
            "eval_episodes",
        )
        for name in positive:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v <= 0:
                raise ValueError(f"{name} must be a positive int, got {v!r}")
        for name in ("disc_updates", "aux_steps", "eval_every"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ValueError(f"{name} must be an int >= 0, got {v!r}")
        if self.n_steps is not None and (not isinstance(self.n_steps, int) or self.n_steps <= 0):
            raise ValueError(f"n_steps must be a positive int or None, got {self.n_steps!r}")
        if self.adapt_disc_lr is not None and not self.adapt_disc_lr > 0:
            raise ValueError(f"adapt_disc_lr must be > 0 or None, got {self.adapt_disc_lr!r}")
        if self.target_gamma is not None and not 0.0 <= self.target_gamma <= 1.0:
            raise ValueError(
                f"target_gamma must lie in [0, 1] or be None, got {self.target_gamma!r}"
            )
        for name in ("gamma", "gae_lambda"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must lie in [0, 1], got {getattr(self, name)!r}")
        for name in ("lr", "disc_lr", "clip_range", "max_grad_norm"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")
        for name in (
            "ent_coef",
            "vf_coef",
            "contrastive_weight",
            "sigma_aug",
            "gen_adv_weight",
            "bc_weight",
            "ppo_bc_weight",
            "distill_weight",
            "obs_norm_epsilon",
            "obs_clip",
        ):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> DTAILGANConfig:
        """A config from a mapping (e.g. a Hydra node); unknown keys raise `ValueError`."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known - {"name"})
        if unknown:
            raise ValueError(f"unknown DTAIL-GAN config keys {unknown}; known: {sorted(known)}")
        return cls(**{k: v for k, v in values.items() if k in known})

    def to_dict(self) -> dict[str, Any]:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()}


@dataclass
class _Phase:
    """Progress of one phase ("source" or "adapt")."""

    env_steps: int = 0
    iterations: int = 0
    wall_time_s: float = 0.0
    task_iterations: list[int] = field(default_factory=lambda: [0, 0])
    """Iterations spent on each task (index 0: source, 1: target)."""


@dataclass
class _Counters:
    iteration: int = 0
    phases: dict[str, _Phase] = field(
        default_factory=lambda: {"source": _Phase(), "adapt": _Phase()}
    )


class DTAILGAN:
    """DTAIL-GAN agent.

    Args:
        source_task: a dtail env name, ``{"name": ..., "physics": {...}}`` or a Gymnasium env
            (Box actions, bounded).
        source_demos: expert demonstrations of the source task.
        config: hyper-parameters (`DTAILGANConfig` or a mapping); None: the defaults.
        seed: seeds network initialization, action noise, sampling and env resets.
        tensorboard_log: folder for TensorBoard scalars (None: no logging).
        verbose: 0 silent, 1 progress bar.
    """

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
        if isinstance(config, Mapping):
            config = DTAILGANConfig.from_dict(config)
        self.config: DTAILGANConfig = config or DTAILGANConfig()
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ValueError(f"seed must be an int >= 0, got {seed!r}")
        self.seed = seed
        self.verbose = verbose
        self.tensorboard_log = None if tensorboard_log is None else str(tensorboard_log)
        self._writer: Any = None
        torch.manual_seed(seed)
        self._rng = np.random.default_rng(seed)
        self.slots: list[TaskSlot] = [TaskSlot.create(0, source_task, source_demos)]
        self.max_obs = self.slots[0].obs_dim
        self.max_act = self.slots[0].act_dim
        c = self.config
        self.embedding = build_mlp(
            self.max_obs, c.embedding_hidden, c.embedding_dim, activation=c.activation
        )
        generator = build_mlp(
            c.embedding_dim, c.generator_hidden, self.max_act, activation=c.activation
        )
        self.generators = nn.ModuleList([generator])  # one per task with `task_heads`
        # one σ per task: a new task explores from log_std_init, whatever the source converged to
        self.log_std = nn.Parameter(torch.full((1, self.max_act), c.log_std_init))
        self.critic = build_mlp(self.max_obs + 1, c.critic_hidden, 1, activation=c.activation)
        with torch.no_grad():  # small initial actions, as SB3 initializes its action net
            generator[-1].weight.mul_(0.01)
            generator[-1].bias.zero_()
        self.discriminators = nn.ModuleList([self._new_discriminator()])
        self.counters = _Counters()
        self.history: list[dict[str, Any]] = []
        self.schedule_state: dict[str, Any] | None = None
        self.best: dict[str, Any] | None = None
        # distillation: source states and the actor frozen when adaptation began
        self.anchor: dict[str, Any] | None = None
        # built from `anchor` on first use: the frozen actor and the noise scale
        self._teacher: tuple[nn.Sequential, np.ndarray] | None = None
        self._envs: dict[int, list[Any]] = {}
        self._replays: dict[int, ReplayBuffer] = {}
        self._refresh_layouts()
        self._build_optimizers()

    # -- tasks, layouts, networks ---------------------------------------------------------

    @property
    def source(self) -> TaskSlot:
        """The source task's slot."""
        return self.slots[0]

    @property
    def target(self) -> TaskSlot | None:
        """The target task's slot (after `adapt`)."""
        return self.slots[1] if len(self.slots) > 1 else None

    def _disc_width(self) -> int:
        return self.max_act if self.config.disc_input == "action" else self.max_obs + self.max_act

    def _new_discriminator(self) -> nn.Sequential:
        c = self.config
        return build_mlp(self._disc_width(), c.disc_hidden, 1, activation=c.activation)

    def _refresh_layouts(self) -> None:
        """Layouts, normalizers and demo buffers for the current padded sizes."""
        specs = [TaskSpec(s.obs_dim, s.act_dim) for s in self.slots]
        self.state_layout = FeatureLayout(specs, include_action=False)
        self.action_layout = FeatureLayout(
            [TaskSpec(s.act_dim, 1) for s in self.slots], include_action=False
        )
        for s in self.slots:
            obs = np.concatenate([t.obs for t in s.demos]).astype(np.float32)
            padded = np.zeros((len(obs), self.max_obs), np.float32)
            padded[:, : s.obs_dim] = obs
            s.obs_rms = RunningMeanStd((self.max_obs,))
            s.obs_rms.update(padded)
            rng_state = s.buffer.get_rng_state() if s.buffer is not None else None
            s.buffer = self._demo_buffer(s)
            if rng_state is not None:
                s.buffer.set_rng_state(rng_state)
        self._masks = [torch.zeros(self.max_act) for _ in self.slots]
        for m, s in zip(self._masks, self.slots, strict=True):
            m[: s.act_dim] = 1.0

    def _demo_buffer(self, s: TaskSlot) -> ReplayBuffer:
        """The task's demonstrations, encoded once: network-ready states and actions."""
        n = s.demos.n_transitions
        buf = ReplayBuffer(n, self.max_obs, self.max_act, seed=self.seed * 1009 + 17 + s.index)
        for i, traj in enumerate(s.demos):
            x = self._encode(traj.obs, s.index)
            a = np.zeros((len(traj), self.max_act), np.float32)
            a[:, : s.act_dim] = s.normalize_actions(np.asarray(traj.acts, np.float32))
            done = np.zeros(len(traj), np.float32)
            done[-1] = float(traj.terminal)
            buf.add(x[:-1], a, 0.0, x[1:], done, episode=i, t=np.arange(len(traj)), task=s.index)
        return buf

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

    def _build_optimizers(self) -> None:
        c = self.config
        self.policy_params = [
            *self.embedding.parameters(),
            *self.generators.parameters(),
            self.log_std,
            *self.critic.parameters(),
        ]
        self.policy_optimizer = torch.optim.Adam(self.policy_params, lr=c.lr)
        self.aux_optimizer = torch.optim.Adam(
            [*self.embedding.parameters(), *self.generators.parameters()], lr=c.lr
        )
        self.disc_optimizers = [
            torch.optim.Adam(d.parameters(), lr=c.disc_lr) for d in self.discriminators
        ]

    def _add_task(self, task: Any, demos: Demonstrations) -> TaskSlot:
        """Adds a task slot, widening the networks (new inputs zero-weighted, so the source
        task's behaviour is unchanged) when the padded sizes grow."""
        slot = TaskSlot.create(len(self.slots), task, demos)
        old_obs, old_act, old_n = self.max_obs, self.max_act, len(self.slots)
        self.slots.append(slot)
        self.max_obs, self.max_act = max(old_obs, slot.obs_dim), max(old_act, slot.act_dim)
        # E: states grow at the end; G and σ: actions grow at the end.
        remap_linear_inputs(self.embedding, self.max_obs, list(range(old_obs)))
        for g in self.generators:
            grow_linear_out(g, self.max_act)
        if self.config.task_heads:
            self.generators.append(copy.deepcopy(self.generators[0]))
        with torch.no_grad():
            log_std = torch.full((old_n + 1, self.max_act), self.config.log_std_init)
            log_std[:old_n, :old_act] = self.log_std.detach()
        self.log_std = nn.Parameter(log_std)
        # critic input: state ⊕ one-hot(task)
        remap_linear_inputs(
            self.critic,
            self.max_obs + old_n + 1,
            list(range(old_obs)) + [self.max_obs + k for k in range(old_n)],
        )
        # discriminators: (state ⊕) action
        if self.config.disc_input == "action":
            positions = list(range(old_act))
        else:
            positions = list(range(old_obs)) + [self.max_obs + k for k in range(old_act)]
        for d in self.discriminators:
            remap_linear_inputs(d, self._disc_width(), positions)
        self.discriminators.append(self._new_discriminator())
        self._refresh_layouts()
        self._build_optimizers()
        return slot

    def _task_index(self, task: Any) -> int:
        if isinstance(task, int | np.integer) and not isinstance(task, bool):
            if not 0 <= int(task) < len(self.slots):
                raise ValueError(
                    f"task index {task} out of range: the agent knows {len(self.slots)} task(s)"
                )
            return int(task)
        ref = as_task_ref(task)
        for s in self.slots:
            if s.ref == ref or (isinstance(task, str) and s.ref.name == task):
                return s.index
        raise ValueError(
            f"unknown task {task!r}; the agent knows {[s.ref.name for s in self.slots]}"
        )

    # -- encoders and policy --------------------------------------------------------------

    def _encode(self, raw: np.ndarray, c: int) -> np.ndarray:
        """Raw states of task c → normalized, zero-padded network inputs (Rust, one pass)."""
        s = self.slots[c]
        return build_inputs(
            np.asarray(raw, np.float32),
            task=c,
            layout=self.state_layout,
            obs_rms=s.obs_rms,
            epsilon=self.config.obs_norm_epsilon,
            clip=self.config.obs_clip,
        )

    def _critic_inputs(self, x: np.ndarray, c: int) -> np.ndarray:
        onehot = np.zeros((len(x), len(self.slots)), np.float32)
        onehot[:, c] = 1.0
        return np.concatenate([x, onehot], axis=1)

    def _disc_inputs(self, x: np.ndarray, a: np.ndarray, c: int) -> np.ndarray:
        """D's inputs for states x (already encoded) and normalized actions a of task c."""
        a = np.clip(a, -1.0, 1.0).astype(np.float32)
        act = build_inputs(a, task=c, layout=self.action_layout)
        if self.config.disc_input == "action":
            return act
        return np.concatenate([x, act], axis=1)

    @property
    def generator(self) -> nn.Sequential:
        """The source task's generator G (the only one without `task_heads`)."""
        return self.generators[0]

    def head(self, c: int) -> nn.Sequential:
        """Task c's generator: its own with `task_heads`, else the shared one."""
        return self.generators[c] if self.config.task_heads else self.generators[0]

    def _mask(self, c: int) -> torch.Tensor:
        """1 on task c's real action dimensions, 0 on the padding (built per layout)."""
        return self._masks[c]

    def _mean_actions(self, x: np.ndarray, c: int) -> np.ndarray:
        return mlp_forward(mlp_forward(x, self.embedding), self.head(c))

    def _act(self, x: np.ndarray, c: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        mean = self._mean_actions(x, c)
        std = np.exp(self.log_std.detach().numpy()[c])
        noise = self._rng.standard_normal(mean.shape).astype(np.float32)
        a = mean + std * noise
        mask = self._mask(c).numpy()
        log_prob = (
            ((-0.5 * noise**2 - np.log(std) - 0.5 * _LOG_2PI) * mask).sum(axis=1).astype(np.float32)
        )
        return a, log_prob, self._value(x, c)

    def _value(self, x: np.ndarray, c: int) -> np.ndarray:
        return mlp_forward(self._critic_inputs(x, c), self.critic).reshape(-1)

    def _evaluate_actions(
        self, c: int
    ) -> Callable[..., tuple[torch.Tensor, torch.Tensor, torch.Tensor]]:
        mask = self._mask(c)

        def evaluate(
            x: torch.Tensor, xc: torch.Tensor, a: torch.Tensor
        ) -> tuple[torch.Tensor, ...]:
            mean = self.head(c)(self.embedding(x))
            log_std = self.log_std[c]
            z = (a - mean) / log_std.exp()
            log_prob = ((-0.5 * z.pow(2) - log_std - 0.5 * _LOG_2PI) * mask).sum(dim=1)
            entropy = ((0.5 + 0.5 * _LOG_2PI + log_std) * mask).sum().expand(len(x))
            return log_prob, entropy, self.critic(xc).reshape(-1)

        return evaluate

    def predict(
        self,
        observation: Any,
        *,
        task: Any = 0,
        deterministic: bool = True,
        state: Any = None,
        episode_start: Any = None,
    ) -> tuple[np.ndarray, None]:
        """Actions for native observations of `task` (name, index or env), SB3-style:
        returns `(action, None)`; one observation gives one action, a batch a batch."""
        c = self._task_index(task)
        s = self.slots[c]
        obs = np.asarray(observation, np.float32)
        single = obs.ndim == 1
        if obs.shape[-1] != s.obs_dim:
            raise ValueError(
                f"observation of task {s.ref.name!r} must have {s.obs_dim} values, "
                f"got shape {obs.shape}"
            )
        x = self._encode(obs.reshape(-1, s.obs_dim), c)
        a = self._mean_actions(x, c)
        if not deterministic:
            a = a + np.exp(self.log_std.detach().numpy()[c]) * self._rng.standard_normal(
                a.shape
            ).astype(np.float32)
        env_a = s.env_actions(a)
        return (env_a[0] if single else env_a), None

    def embed(self, observation: Any, *, task: Any = 0) -> np.ndarray:
        """Task embeddings z = E(s) of native observations of `task`."""
        c = self._task_index(task)
        obs = np.asarray(observation, np.float32).reshape(-1, self.slots[c].obs_dim)
        return mlp_forward(self._encode(obs, c), self.embedding)

    # -- one iteration --------------------------------------------------------------------

    def _env_pool(self, c: int) -> list[Any]:
        if c not in self._envs:
            self._envs[c] = [self.slots[c].ref.make(seed=None) for _ in range(self.config.n_envs)]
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

    def _iterate(self, c: int, phase: str) -> dict[str, float]:
        cfg = self.config
        slot = self.slots[c]
        assert slot.buffer is not None
        n_steps = cfg.n_steps or slot.horizon
        # 1. roll out π in the task's envs
        ro = collect_rollout(
            self._env_pool(c),
            reset_seeds=self._reset_seeds(),
            n_steps=n_steps,
            encode=lambda raw: self._encode(raw, c),
            act=lambda x: self._act(x, c),
            value=lambda x: self._value(x, c),
            to_env_action=slot.env_actions,
        )
        x_flat = ro.flat("inputs")
        a_flat = ro.flat("actions")
        # 2. discriminator: expert pairs vs agent pairs (recent rollouts)
        replay = self._agent_replay(c, len(x_flat))
        replay.add(
            x_flat,
            a_flat,
            0.0,
            x_flat,
            0.0,
            episode=self.counters.iteration,
            t=ro.flat("steps"),
            task=c,
        )
        disc = self.discriminators[c]
        stats: dict[str, float] = {}
        for _ in range(cfg.disc_updates):
            e = slot.buffer.sample(cfg.disc_batch_size)
            expert_in = torch.from_numpy(self._disc_inputs(e.obs, e.act, c))
            parts = []
            if cfg.agent_pairs in ("rollout", "both"):
                r = replay.sample(cfg.disc_batch_size)
                parts.append(self._disc_inputs(r.obs, r.act, c))
            if cfg.agent_pairs in ("generated", "both"):
                g = slot.buffer.sample(cfg.disc_batch_size)
                parts.append(self._disc_inputs(g.obs, self._mean_actions(g.obs, c), c))
            agent_in = torch.from_numpy(np.concatenate(parts))
            stats = discriminator_step(
                disc,
                self.disc_optimizers[c],
                expert_in,
                agent_in,
                max_grad_norm=cfg.max_grad_norm,
                grad_penalty=cfg.disc_grad_penalty,
            )
        # 3. learned reward, advantages (Rust GAE), PPO
        logits = mlp_forward(self._disc_inputs(x_flat, a_flat, c), disc).reshape(
            ro.inputs.shape[:2]
        )
        gamma = cfg.gamma if c == 0 or cfg.target_gamma is None else cfg.target_gamma
        rew = rewards.from_logits(logits, cfg.reward_kind) + gamma * ro.truncated_value
        last_values = self._value(ro.last_inputs, c)
        adv, ret = gae(
            rew,
            ro.values,
            ro.episode_starts,
            last_values,
            ro.last_done,
            gamma=gamma,
            gae_lambda=cfg.gae_lambda,
        )
        ppo = ppo_update(
            evaluate=self._evaluate_actions(c),
            parameters=self.policy_params,
            optimizer=self.policy_optimizer,
            inputs=torch.from_numpy(x_flat),
            critic_inputs=torch.from_numpy(self._critic_inputs(x_flat, c)),
            actions=torch.from_numpy(a_flat),
            old_log_probs=torch.from_numpy(ro.flat("log_probs")),
            advantages=torch.from_numpy(adv.reshape(-1)),
            returns=torch.from_numpy(ret.reshape(-1)),
            rng=self._rng,
            n_epochs=cfg.n_epochs,
            batch_size=cfg.batch_size,
            clip_range=cfg.clip_range,
            ent_coef=cfg.ent_coef,
            vf_coef=cfg.vf_coef,
            max_grad_norm=cfg.max_grad_norm,
            target_kl=cfg.target_kl,
            extra_loss=self._ppo_extra_loss(c, phase),
        )
        # 4. contrastive loss, generator's adversarial loss, optional BC
        aux = self._aux_steps(c, adapting=phase == "adapt")
        stats.update(
            {
                "reward/mean_learned": float(np.mean(rew)),
                "ppo/policy_loss": ppo.policy_loss,
                "ppo/value_loss": ppo.value_loss,
                "ppo/entropy": ppo.entropy,
                "ppo/approx_kl": ppo.approx_kl,
                "ppo/clip_fraction": ppo.clip_fraction,
                **aux,
            }
        )
        if ro.episode_returns:
            stats["rollout/true_return"] = float(np.mean(ro.episode_returns))
            stats["rollout/success"] = float(np.mean(ro.episode_successes))
        self.counters.iteration += 1
        p = self.counters.phases[phase]
        p.env_steps += ro.n_transitions
        p.iterations += 1
        p.task_iterations[c] += 1
        return stats

    def _ppo_extra_loss(self, c: int, phase: str) -> Callable[[], torch.Tensor] | None:
        """The terms added to every PPO minibatch: distillation (adaptation) and BC."""
        cfg = self.config
        distill = phase == "adapt" and self.anchor is not None
        if not distill and cfg.ppo_bc_weight == 0:
            return None
        demos = self.slots[c].buffer
        assert demos is not None

        def extra() -> torch.Tensor:
            total = self._distill_loss() if distill else torch.zeros(())
            if cfg.ppo_bc_weight > 0:
                d = demos.sample(cfg.batch_size)
                mean = self.head(c)(self.embedding(torch.from_numpy(d.obs)))
                total = total + cfg.ppo_bc_weight * self._bc_term(mean, d.act, c)
            return total

        return extra

    def _bc_term(self, actions: torch.Tensor, demo_actions: np.ndarray, c: int) -> torch.Tensor:
        """mean ‖a − a_demo‖² over the task's real action dimensions."""
        mask = self._mask(c)
        return ((actions - torch.from_numpy(demo_actions)).pow(2) * mask).sum(1).mean()

    def _distill_loss(self) -> torch.Tensor:
        """The distillation term on a minibatch of source states (see `distill_weight`)."""
        assert self.anchor is not None
        cfg = self.config
        d = self.source.obs_dim
        if self._teacher is None:
            e0, g0 = copy.deepcopy(self.embedding), copy.deepcopy(self.head(0))
            e0.load_state_dict(self.anchor["embedding"])
            g0.load_state_dict(self.anchor["generator"])
            self._teacher = (
                nn.Sequential(e0, g0).requires_grad_(False),
                self._aug_scale(self.source)[:d],
            )
        teacher, scale = self._teacher
        pool = self.anchor["obs"]
        x = pool[self._rng.integers(0, len(pool), cfg.distill_batch_size)]
        x[:, :d] += self._rng.standard_normal((len(x), d)).astype(np.float32) * scale
        xt = torch.from_numpy(x)
        with torch.no_grad():
            a0 = teacher(xt)
        mean = self.head(0)(self.embedding(xt))
        return cfg.distill_weight * ((mean - a0).pow(2) * self._mask(0)).sum(1).mean()

    def _make_anchor(self, own_states: np.ndarray) -> None:
        """Freezes the actor and collects the distillation states (demos + own rollouts)."""
        src = self.source.buffer
        assert src is not None
        own = np.zeros((len(own_states), self.max_obs), np.float32)
        own[:, : own_states.shape[1]] = own_states  # inputs grow at the end when padding
        self.anchor = {
            "obs": np.concatenate([np.array(src.obs, dtype=np.float32), own]),
            "embedding": _state_copy(self.embedding),
            "generator": _state_copy(self.head(0)),
        }
        self._teacher = None

    def _aux_steps(self, c: int, *, adapting: bool) -> dict[str, float]:
        cfg = self.config
        distill = adapting and self.anchor is not None
        if cfg.aux_steps == 0 or (
            cfg.contrastive_weight == 0
            and cfg.gen_adv_weight == 0
            and cfg.bc_weight == 0
            and not distill
        ):
            return {}
        slot = self.slots[c]
        assert slot.buffer is not None
        others = [s for s in self.slots if s.index != c] if adapting else []
        scale = self._aug_scale(slot)
        disc = self.discriminators[c]
        totals = {"aux/contrastive": 0.0, "aux/generator_adv": 0.0, "aux/bc": 0.0}
        for _ in range(cfg.aux_steps):
            d = slot.buffer.sample(cfg.aux_batch_size)
            x = torch.from_numpy(d.obs)
            z = self.embedding(x)
            loss = torch.zeros(())
            if cfg.contrastive_weight > 0:
                eps = self._rng.standard_normal(d.obs.shape).astype(np.float32) * scale
                with torch.no_grad():
                    z_pos = self.embedding(torch.from_numpy(d.obs + eps))
                con = losses.contrastive_cosine(z, z_pos, torch.ones(len(z), dtype=torch.bool))
                for o in others:
                    assert o.buffer is not None
                    with torch.no_grad():
                        z_neg = self.embedding(
                            torch.from_numpy(o.buffer.sample(cfg.aux_batch_size).obs)
                        )
                    con = con + losses.contrastive_cosine(
                        z, z_neg, torch.zeros(len(z), dtype=torch.bool)
                    )
                loss = loss + cfg.contrastive_weight * con
                totals["aux/contrastive"] += float(con.detach()) / cfg.aux_steps
            a_gen = self.head(c)(z)
            if cfg.gen_adv_weight > 0:
                a_clip = a_gen.clamp(-1.0, 1.0) * self._mask(c)
                d_in = a_clip if cfg.disc_input == "action" else torch.cat([x, a_clip], dim=1)
                logits = disc(d_in).reshape(-1)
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
        self._check_steps(total_timesteps)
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
        schedule: Schedule,
        total_timesteps: int,
        checkpoint_path: str | os.PathLike[str] | None = None,
        checkpoint_every: int = 10,
        callback: Callable[[DTAILGAN, dict[str, float]], bool | None] | None = None,
    ) -> DTAILGAN:
        """Adapts to `target_task` from the source-trained agent: at every iteration the
        `schedule` decides whether to review the source task or learn the target task, until
        the adaptation phase has `total_timesteps` env steps (reviews included).

        A resumed agent (loaded from an adaptation checkpoint) continues its phase; the
        schedule given must then be of the kind it was checkpointed with, and its saved
        state is restored into it.
        """
        self._check_steps(total_timesteps)
        if not isinstance(schedule, Schedule):
            raise TypeError(f"schedule must be a dtail schedule, got {type(schedule).__name__}")
        ref = as_task_ref(target_task)
        if self.target is None:
            if ref == self.source.ref:
                raise ValueError("the target task is the source task")
            distill = self.config.distill_weight > 0
            own = self._replays.get(0) if distill else None  # the source's last rollouts
            own_states = np.array(own.obs) if own is not None else np.zeros((0, self.max_obs))
            self._add_task(ref, target_demos)
            if distill:
                self._make_anchor(own_states.astype(np.float32, copy=False))
        elif self.target.ref != ref:
            raise ValueError(
                f"this agent already adapts to {self.target.ref.name!r}, not {ref.name!r}"
            )
        if self.schedule_state is not None:
            schedule.load_state_dict(self.schedule_state)
        self._schedule = schedule

        def pick() -> int:
            review = schedule.step()
            self.schedule_state = schedule.state_dict()
            return 0 if review else 1

        return self._loop(
            "adapt", total_timesteps, pick, checkpoint_path, checkpoint_every, callback
        )

    @staticmethod
    def _check_steps(total_timesteps: int) -> None:
        if (
            isinstance(total_timesteps, bool)
            or not isinstance(total_timesteps, int)
            or total_timesteps <= 0
        ):
            raise ValueError(f"total_timesteps must be a positive int, got {total_timesteps!r}")

    def _loop(
        self,
        phase: str,
        total: int,
        pick: Callable[[], int],
        checkpoint_path: str | os.PathLike[str] | None,
        checkpoint_every: int,
        callback: Callable[[DTAILGAN, dict[str, float]], bool | None] | None,
    ) -> DTAILGAN:
        p = self.counters.phases[phase]
        bar = None
        if self.verbose:
            from tqdm.auto import tqdm

            bar = tqdm(
                total=total,
                initial=min(p.env_steps, total),
                unit="step",
                desc=f"DTAIL-GAN {phase}",
                dynamic_ncols=True,
            )
        try:
            while p.env_steps < total:
                t0 = time.perf_counter()
                before = p.env_steps
                self._set_learning_rates(1.0 - p.env_steps / total, phase)
                c = pick()
                stats = self._iterate(c, phase)
                stats["task"] = c
                if self.config.eval_every and p.iterations % self.config.eval_every == 0:
                    self._evaluate_during_training(phase)
                    self._track_best(phase)
                p.wall_time_s += time.perf_counter() - t0
                self._log(stats, phase)
                if bar is not None:
                    bar.update(min(p.env_steps, total) - min(before, total))
                    if "rollout/success" in stats:
                        bar.set_postfix(
                            task=self.slots[c].ref.name, success=f"{stats['rollout/success']:.2f}"
                        )
                if checkpoint_path is not None and p.iterations % checkpoint_every == 0:
                    self.save(checkpoint_path)
                if callback is not None and callback(self, stats) is False:
                    break
        finally:
            if bar is not None:
                bar.close()
        best = self.best if self.config.select_best else None
        if (
            p.env_steps >= total
            and best
            and best.get("phase") == phase
            and not best.get("restored")
        ):
            self._load_policy(best["policy"])
            best["restored"] = True
        if checkpoint_path is not None:
            self.save(checkpoint_path)
        return self

    def _set_learning_rates(self, remaining: float, phase: str) -> None:
        cfg = self.config
        frac = max(remaining, 0.0) if cfg.lr_schedule == "linear" else 1.0
        disc_lr = cfg.adapt_disc_lr if phase == "adapt" and cfg.adapt_disc_lr else cfg.disc_lr
        for opt, base in (
            (self.policy_optimizer, cfg.lr),
            (self.aux_optimizer, cfg.lr),
            *((o, disc_lr) for o in self.disc_optimizers),
        ):
            for group in opt.param_groups:
                group["lr"] = base * frac

    def _policy_state(self) -> dict[str, Any]:
        return {
            "embedding": _state_copy(self.embedding),
            "generators": _state_copy(self.generators),
            "critic": _state_copy(self.critic),
            "log_std": self.log_std.detach().clone(),
        }

    def _load_policy(self, state: Mapping[str, Any]) -> None:
        self.embedding.load_state_dict(state["embedding"])
        self.generators.load_state_dict(state["generators"])
        self.critic.load_state_dict(state["critic"])
        with torch.no_grad():
            self.log_std.copy_(state["log_std"])

    def _track_best(self, phase: str) -> None:
        if not self.config.select_best:
            return
        latest = [h for h in self.history if h["iteration"] == self.counters.iteration]
        if not latest:
            return
        score = float(np.mean([h["success"] for h in latest]))
        if self.best is None or self.best.get("phase") != phase or score >= self.best["score"]:
            self.best = {
                "phase": phase,
                "score": score,
                "iteration": self.counters.iteration,
                "policy": self._policy_state(),
                "restored": False,
            }

    def _evaluate_during_training(self, phase: str) -> None:
        from dtail.eval import curve_base_seed, evaluate

        for s in self.slots:
            res = evaluate(
                self,
                s.ref.name,
                n_episodes=self.config.eval_episodes,
                seed=curve_base_seed(self.seed),
                physics=dict(s.ref.physics) if s.ref.physics else None,
                task=s.index,
            )
            self.history.append(
                {
                    "env_steps": self.counters.phases["source"].env_steps
                    + self.counters.phases["adapt"].env_steps,
                    "phase": phase,
                    "task": s.ref.name,
                    "role": "source" if s.index == 0 else "target",
                    "success": res.success_rate,
                    "return": res.mean_return,
                    "iteration": self.counters.iteration,
                }
            )
            self._scalar(f"eval/{s.ref.name}/success", res.success_rate)
            self._scalar(f"eval/{s.ref.name}/return", res.mean_return)

    def _scalar(self, tag: str, value: float) -> None:
        if self.tensorboard_log is None:
            return
        if self._writer is None:
            from torch.utils.tensorboard import SummaryWriter

            self._writer = SummaryWriter(self.tensorboard_log)
        step = self.counters.phases["source"].env_steps + self.counters.phases["adapt"].env_steps
        self._writer.add_scalar(tag, value, step)

    def _log(self, stats: dict[str, float], phase: str) -> None:
        if self.tensorboard_log is None:
            return
        name = self.slots[int(stats["task"])].ref.name
        for k, v in stats.items():
            if k != "task":
                self._scalar(f"{phase}/{name}/{k}", float(v))
        self._writer.flush()

    # -- checkpoints ----------------------------------------------------------------------

    def state_dict(self) -> dict[str, Any]:
        """Everything a resumed run needs: networks, optimizers, normalizers (rebuilt from
        the stored demonstrations), schedule state, generator states, counters, history."""
        tasks = []
        for s in self.slots:
            with tempfile.TemporaryDirectory() as tmp:
                path = save_demos(s.demos, Path(tmp) / "demos.npz")
                tasks.append(
                    {
                        "ref": s.ref.to_dict(),
                        "demos": Path(path).read_bytes(),
                        "buffer_rng": s.buffer.get_rng_state() if s.buffer else None,
                    }
                )
        return {
            "format": _FORMAT,
            "format_version": _FORMAT_VERSION,
            "config": self.config.to_dict(),
            "seed": self.seed,
            "tasks": tasks,
            "embedding": self.embedding.state_dict(),
            "generators": self.generators.state_dict(),
            "log_std": self.log_std.detach().clone(),
            "critic": self.critic.state_dict(),
            "discriminators": [d.state_dict() for d in self.discriminators],
            "policy_optimizer": self.policy_optimizer.state_dict(),
            "aux_optimizer": self.aux_optimizer.state_dict(),
            "disc_optimizers": [o.state_dict() for o in self.disc_optimizers],
            "rng": self._rng.bit_generator.state,
            "torch_rng": torch.get_rng_state(),
            "counters": {
                "iteration": self.counters.iteration,
                "phases": {k: asdict(v) for k, v in self.counters.phases.items()},
            },
            "history": list(self.history),
            "schedule_state": self.schedule_state,
            "agent_replays": {c: _buffer_bytes(b) for c, b in self._replays.items()},
            "best": self.best,
            "anchor": self.anchor,
        }

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Writes a checkpoint to `path` atomically (temporary file + rename)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        state = self.state_dict()
        return atomic_write(path, lambda f: torch.save(state, f))

    @classmethod
    def load(
        cls,
        path: str | os.PathLike[str],
        *,
        config: DTAILGANConfig | Mapping[str, Any] | None = None,
        tensorboard_log: str | os.PathLike[str] | None = None,
        verbose: int = 1,
    ) -> DTAILGAN:
        """Restores a checkpoint written by `save`. If `config` is given it must equal the
        checkpoint's (a checkpoint from another configuration raises `ValueError`)."""
        path = Path(path)
        if not path.exists():
            raise FileNotFoundError(f"no DTAIL-GAN checkpoint at {path}")
        try:
            state = torch.load(path, map_location="cpu", weights_only=False)
        except Exception as e:
            raise ValueError(f"{path} is not a readable DTAIL-GAN checkpoint: {e}") from e
        if not isinstance(state, dict) or state.get("format") != _FORMAT:
            raise ValueError(f"{path} is not a DTAIL-GAN checkpoint")
        if state.get("format_version") != _FORMAT_VERSION:
            raise ValueError(
                f"{path} has checkpoint version {state.get('format_version')}, "
                f"this dtail reads {_FORMAT_VERSION}"
            )
        saved = DTAILGANConfig.from_dict(state["config"])
        if config is not None:
            want = DTAILGANConfig.from_dict(config) if isinstance(config, Mapping) else config
            diff = {
                k: (v, getattr(want, k))
                for k, v in saved.to_dict().items()
                if (
                    list(getattr(want, k))
                    if isinstance(getattr(want, k), tuple)
                    else getattr(want, k)
                )
                != v
            }
            if diff:
                raise ValueError(
                    f"{path} is a checkpoint of another configuration: {diff} (saved, given)"
                )
        demos = []
        for t in state["tasks"]:
            with tempfile.TemporaryDirectory() as tmp:
                p = Path(tmp) / "demos.npz"
                p.write_bytes(t["demos"])
                demos.append(load_demos(p))
        agent = cls(
            state["tasks"][0]["ref"],
            demos[0],
            config=saved,
            seed=state["seed"],
            tensorboard_log=tensorboard_log,
            verbose=verbose,
        )
        for t, d in zip(state["tasks"][1:], demos[1:], strict=True):
            agent._add_task(t["ref"], d)
        agent.embedding.load_state_dict(state["embedding"])
        if "generators" in state:
            agent.generators.load_state_dict(state["generators"])
        else:  # checkpoints written before task heads existed
            agent.generators[0].load_state_dict(state["generator"])
        with torch.no_grad():
            agent.log_std.copy_(state["log_std"])
        agent.critic.load_state_dict(state["critic"])
        for d, sd in zip(agent.discriminators, state["discriminators"], strict=True):
            d.load_state_dict(sd)
        agent.policy_optimizer.load_state_dict(state["policy_optimizer"])
        agent.aux_optimizer.load_state_dict(state["aux_optimizer"])
        for o, sd in zip(agent.disc_optimizers, state["disc_optimizers"], strict=True):
            o.load_state_dict(sd)
        for s, t in zip(agent.slots, state["tasks"], strict=True):
            if t["buffer_rng"] is not None and s.buffer is not None:
                s.buffer.set_rng_state(t["buffer_rng"])
        agent._rng.bit_generator.state = state["rng"]
        torch.set_rng_state(state["torch_rng"])
        agent.counters.iteration = state["counters"]["iteration"]
        agent.counters.phases = {k: _Phase(**v) for k, v in state["counters"]["phases"].items()}
        agent.history = list(state["history"])
        agent.schedule_state = state["schedule_state"]
        agent._replays = {int(c): _buffer_from_bytes(b) for c, b in state["agent_replays"].items()}
        agent.best = state.get("best")
        agent.anchor = state.get("anchor")
        return agent

    def close(self) -> None:
        """Closes the agent's envs and TensorBoard writer."""
        for pool in self._envs.values():
            for env in pool:
                env.close()
        self._envs.clear()
        if self._writer is not None:
            self._writer.close()
            self._writer = None

    def __repr__(self) -> str:
        tasks = " → ".join(s.ref.name for s in self.slots)
        steps = {k: v.env_steps for k, v in self.counters.phases.items()}
        return f"DTAILGAN({tasks}, env_steps={steps})"


def _state_copy(module: nn.Module) -> dict[str, torch.Tensor]:
    """A detached copy of `module`'s state dict (a snapshot that later steps do not change)."""
    return {k: v.detach().clone() for k, v in module.state_dict().items()}


def _buffer_bytes(buf: ReplayBuffer) -> bytes:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "buffer.dtrb"
        buf.save(path)
        return path.read_bytes()


def _buffer_from_bytes(data: bytes) -> ReplayBuffer:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "buffer.dtrb"
        path.write_bytes(data)
        return ReplayBuffer.load(path)
