"""Feature alignment across domains (DAIL-GAN, thesis chapter 3) or tasks (TAIL-GAN,
chapter 4): a feature extractor F: (s, a) → f shared by every domain, a generator
G: f → a of the learner's domain, a discriminator D: f → ℓ, the alignment loss

    L_F = E ‖F(s_E^t, a_E^t) − F(s_L^t, G(F(s_E^t, a_E^t)))‖₂

over expert and learner transitions paired at the same step index t, and the three
updates of thesis Algorithm 2 in its order (F, then D, then G; DESIGN.md §4.2):

- F descends BCE(D(F(E)), 1) + BCE(D(F(L)), 0) + λ·L_F (it *ascends* D's log-likelihood
  minus λ·L_F: domain-specific and domain-shared features);
- D descends the same BCE (the core's `discriminator_step`, optional R1 penalty);
- G descends λ·L_F + BCE(D(F(s_L^t, G(f_E))), 1) (non-saturating −log D).

"Domains" are indices into the list of `DomainSpec` the networks are built for: DAIL-GAN
uses (expert domain, learner domain), TAIL-GAN (source task, target task). States and
actions enter F already encoded (normalized states, actions in [-1, 1] or one-hot), each
domain at its own size; `inputs="pad"` zero-pads them to the largest sizes (one input
layer, as DTAIL-GAN's padding), `inputs="per_domain"` gives each domain its own input
layer in front of a shared trunk.

Discrete learner actions: G emits a Gumbel-softmax relaxed one-hot (temperature τ) that F
reads like the one-hot rollout actions, so L_F's gradient reaches G.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import torch
from torch import nn

from dtail import losses
from dtail.agents.core.base import AdversarialConfig
from dtail.agents.core.discriminator import discriminator_step
from dtail.agents.core.learners import adam
from dtail.agents.core.networks import build_mlp
from dtail.agents.core.rollout import Rollout
from dtail.data import Demonstrations, ReplayBuffer, ReplaySample

__all__ = [
    "INPUTS",
    "PAIRINGS",
    "SIZES",
    "AlignmentConfig",
    "AlignmentNetworks",
    "CollapseWatch",
    "DomainSpec",
    "FeatureExtractor",
    "Generator",
    "aligned_batch",
    "aligned_steps",
    "gumbel_noise",
    "sample_aligned_rows",
    "variance_floor",
]

SIZES: dict[str, dict[str, tuple[int, ...]]] = {
    "low": {"feature_hidden": (32, 32), "feature": (16,), "generator": (32, 32), "disc": (32, 32)},
    "high": {
        "feature_hidden": (128, 128),
        "feature": (64,),
        "generator": (128, 64),
        "disc": (128, 64),
    },
}
"""Thesis Table 3.2: F's hidden layers and feature size, G's and D's hidden layers."""
INPUTS = ("pad", "per_domain")
PAIRINGS = ("normalized", "cut")
ABSORBING_VALUES = ("counts", "hold")
_CHANCE_BCE = 2.0 * math.log(2.0)
"""BCE(ℓ, 1) + BCE(ℓ, 0) at ℓ = 0: a discriminator's loss when it cannot tell the two apart."""


@dataclass(frozen=True)
class DomainSpec:
    """A domain as F sees it: encoded state size, action size (one-hot size if Discrete),
    whether actions are discrete, and its horizon (for time alignment)."""

    obs_dim: int
    act_dim: int
    discrete: bool
    horizon: int

    @classmethod
    def of(cls, slot: Any) -> DomainSpec:
        """The spec of an agent's `TaskSlot`."""
        return cls(slot.obs_dim, slot.act_dim, slot.discrete, slot.horizon)


@dataclass
class AlignmentConfig(AdversarialConfig):
    """The feature alignment's settings, shared by DAIL-GAN and TAIL-GAN (each agent's
    config extends it): the core's `disc_updates`, `disc_batch_size`, `disc_lr` and
    `disc_replay_rollouts` apply to F, G and D."""

    learner: str = "trpo"
    """π's optimizer: "trpo" (the thesis's policy gradient) or "ppo"."""
    lam: float = 1.0
    """λ, the weight of the alignment loss L_F in F's and G's losses (≥ 0)."""
    pairing: str = "normalized"
    """How expert (source) and learner (target) steps are paired when the horizons differ:
    "normalized" (t_L = ⌊t_E · H_L / H_E⌋) or "cut" (t_L = t_E; expert steps past the
    shorter horizon are not aligned)."""
    inputs: str = "pad"
    """F's inputs: "pad" (zero-padded to the larger domain's sizes, one input layer) or
    "per_domain" (one input layer per domain)."""
    size: str = "low"
    """Thesis Table 3.2: "low" (F 32-32 → 16, G and D 32-32) or "high" (128-128 → 64,
    128-64)."""
    gumbel_tau: float = 1.0
    """Temperature of G's Gumbel-softmax relaxed one-hot (Discrete learner actions)."""
    normalize_reward: bool = True
    """Divide the learned reward by the running std of its discounted return (as GAIL)."""
    absorbing: bool = True
    """Absorbing states (Kostrikov et al. 2019, DAC): an episode that *terminates* enters an
    absorbing state, and its terminal step earns γ/(1 − γ)·r(ℓ_abs), the absorbing state's
    reward forever. D's logit of that one state is its maximum-likelihood value from the
    counts, ℓ_abs = log(p_E / p_L) with p the terminations per transition of the expert's
    demonstrations and of every learner rollout D was trained on (Jeffreys-smoothed,
    `absorbing_logit`). Without it (the thesis), ending an episode is worth 0 whatever D
    says, which a reward of one sign turns into a bias: softplus(ℓ) > 0 pays for surviving,
    log D < 0 for ending early."""
    absorbing_value: str = "counts"
    """What the absorbing state is worth per step (`absorbing: true`): "counts" (DAC, the
    logit ℓ_abs of the termination counts above) or "hold" — the episode's end is read as
    its last state held forever, so the terminal step earns γ/(1 − γ)·r of its own
    transition: ending in a state D finds expert-like pays as much as staying there, ending
    in an un-expert-like one as little. For learner domains whose episodes end at the goal
    (Acrobot) while the expert's never end (Pendulum holds the top): with "counts" such an
    ending looks un-expert-like whatever state it is reached in. Only an exactly constant
    reward leaves an ending neutral: with "hold" any terminal state whose reward is a little
    above the rest is worth ending in, so where episodes end by failing (CartPole) the
    learner learns to fall at once, even with an untrained D (docs/agents.md)."""
    feature_spread: float = 0.0
    """μ ≥ 0, the weight of a variance floor in F's loss: μ·mean_j max(0, 1 − std_j), the
    std of each feature over the step's expert rows and over its learner rows (VICReg's
    variance term, Bardes et al. 2022). L_F has a trivial minimizer, a constant F, at which
    D can tell nothing apart and the alignment's reward is the constant softplus(0) = ln 2;
    on Door → Hammer our F went there (per-feature std 0.001; docs/results.md "Session 17").
    0: off (the thesis; the default)."""
    train_networks: bool = True
    """False: F, G and D (and TAIL-GAN's D_T) keep their initial weights while the absorbing
    state's counts still accrue — the control that shows what knowing only *whether* the
    expert's episodes end is worth (`absorbing: true`), with no feature alignment at all."""

    _choices: ClassVar[dict[str, tuple[str, ...]]] = {
        **AdversarialConfig._choices,
        "pairing": PAIRINGS,
        "inputs": INPUTS,
        "absorbing_value": ABSORBING_VALUES,
        "size": tuple(SIZES),
    }
    _positive: ClassVar[tuple[str, ...]] = (*AdversarialConfig._positive, "gumbel_tau")
    _nonnegative: ClassVar[tuple[str, ...]] = (
        *AdversarialConfig._nonnegative,
        "lam",
        "feature_spread",
    )

    def _value_problems(self, skip: set[str]) -> list[str]:
        problems = super()._value_problems(skip)
        held = not skip & {"absorbing", "absorbing_value"} and self.absorbing_value == "hold"
        if held and not self.absorbing:
            problems.append(
                "absorbing_value 'hold' values the absorbing state: set absorbing: true"
            )
        return problems


def absorbing_reward(
    config: AlignmentConfig, rew: np.ndarray, from_counts: Callable[[], float]
) -> float | np.ndarray | None:
    """The absorbing state's per-step reward for `AdversarialAgent._shaped`: None without
    absorbing states; `absorbing_value` "hold": each step's own learned reward `rew`;
    "counts": `from_counts()`, the reward of the counts' logit ℓ_abs."""
    if not config.absorbing:
        return None
    return rew if config.absorbing_value == "hold" else from_counts()


def absorbing_logit(
    expert_terminal: float, expert_steps: float, learner_terminal: float, learner_steps: float
) -> float:
    """ℓ_abs = log(p_E / p_L): D's maximum-likelihood logit of the absorbing state, one point
    met `terminal` times per `steps` transitions by each side, with p = (terminal + ½) /
    (steps + 1) (Jeffreys smoothing); 0, D's "can't tell" (an untrained D's logits are near
    0), until D has seen a learner transition and while neither side has ever terminated
    (else the smoothing alone would read the two sample sizes as rates)."""
    if learner_steps == 0 or (expert_terminal == 0 and learner_terminal == 0):
        return 0.0
    p_e = (expert_terminal + 0.5) / (expert_steps + 1.0)
    p_l = (learner_terminal + 0.5) / (learner_steps + 1.0)
    return float(np.log(p_e) - np.log(p_l))


class TerminalCounts:
    """Terminations and transitions of each discriminator's expert data (demonstrations,
    fixed) and of the learner rollouts the discriminators were trained on: what the
    absorbing state's logits are estimated from (`AlignmentConfig.absorbing`).

    Args:
        experts: each discriminator's expert demonstrations (DAIL-GAN: the expert domain's;
            TAIL-GAN: the source's for the aligned D, the target's for D_T).
    """

    def __init__(self, experts: Sequence[Demonstrations]) -> None:
        self.experts = [
            [float(sum(bool(t.terminal) for t in d)), float(d.n_transitions)] for d in experts
        ]
        self.learner = [0.0, 0.0]

    def observe(self, ro: Rollout) -> None:
        """Counts a learner rollout's terminations (call where D trains on it)."""
        self.learner[0] += float(ro.terminated.sum())
        self.learner[1] += float(ro.n_transitions)

    def logit(self, expert: int = 0) -> float:
        """ℓ_abs of discriminator `expert` (`absorbing_logit`)."""
        return absorbing_logit(*self.experts[expert], *self.learner)

    def state(self) -> dict[str, list[float]]:
        """The learner's counts (the experts' come from the demonstrations)."""
        return {"learner": list(self.learner)}

    def load(self, state: Mapping[str, Any] | None) -> None:
        """Restores `state` (None: a checkpoint from before absorbing states; counts stay)."""
        if state is not None:
            self.learner = [float(x) for x in state["learner"]]


def variance_floor(features: torch.Tensor) -> torch.Tensor:
    """mean_j max(0, 1 − std_j) over the rows of `features` `(n, d)`: 0 once every feature
    varies with a std of at least 1, up to 1 for a constant F (VICReg's variance term)."""
    std = torch.sqrt(features.var(dim=0) + 1e-4)
    return torch.relu(1.0 - std).mean()


class CollapseWatch:
    """Warns, once, when F has collapsed: for `updates` network updates in a row its
    features' mean per-feature std (`align/feature_std`) stayed below `std` while D's BCE on
    them (`align/feature_adv`, without R1's penalty) stayed within `tol` of 2 ln 2, chance.
    L_F is minimized by a constant F; there D sees one point for expert and learner, and the
    alignment's reward is a constant that teaches π nothing. Seen here: TAIL-GAN on Door →
    Hammer (std 0.001, docs/results.md "Session 17"), DAIL-GAN at λ 1 on Pendulum → Acrobot
    (docs/agents.md) and on Hammer → Hammer (mass 1) (std 0.001, docs/results.md "Session
    30"); freshly initialized features have a std of about 0.1. The streak is not saved in
    checkpoints: a resumed run counts from 0."""

    def __init__(self, *, std: float = 0.01, tol: float = 0.01, updates: int = 50) -> None:
        self.std, self.tol, self.updates = std, tol, updates
        self.streak = 0
        self.warned = False

    def observe(self, stats: Mapping[str, float]) -> None:
        """Counts one update from its stats; warns (`RuntimeWarning`) when the streak of
        collapsed updates reaches `updates`."""
        collapsed = (
            stats["align/feature_std"] < self.std
            and abs(stats["align/feature_adv"] - _CHANCE_BCE) < self.tol
        )
        self.streak = self.streak + 1 if collapsed else 0
        if self.streak >= self.updates and not self.warned:
            self.warned = True
            warnings.warn(
                f"F's features have collapsed: for {self.updates} updates their mean "
                f"per-feature std stayed below {self.std} (now "
                f"{stats['align/feature_std']:.2g}) and D's BCE on them at 2 ln 2, so D "
                "cannot tell expert from learner and the alignment's reward is a constant. "
                "Lower `lam` or set `feature_spread` > 0 (docs/agents.md)",
                RuntimeWarning,
                stacklevel=2,
            )


def gumbel_noise(rng: np.random.Generator, n: int, k: int) -> np.ndarray:
    """(n, k) float32 Gumbel(0, 1) samples (G's relaxed one-hot for Discrete actions)."""
    u = rng.random((n, k)).clip(1e-12, 1.0 - 1e-7)
    return -np.log(-np.log(u)).astype(np.float32)


class FeatureExtractor(nn.Module):
    """F: (s, a) of a domain → f (tanh hidden layers, linear output).

    Args:
        domains: the domains F reads.
        hidden: hidden layer sizes (the first is the input layer's output).
        feature_dim: size of f.
        inputs: "pad" (one input layer on zero-padded (s ⊕ a)) or "per_domain" (one input
            layer per domain on its own (s ⊕ a)).
    """

    def __init__(
        self,
        domains: Sequence[DomainSpec],
        *,
        hidden: Sequence[int],
        feature_dim: int,
        inputs: str,
        activation: str = "tanh",
    ) -> None:
        super().__init__()
        if inputs not in INPUTS:
            raise ValueError(f"inputs must be one of {INPUTS}, got {inputs!r}")
        if not hidden:
            raise ValueError("F needs at least one hidden layer")
        self.domains = tuple(domains)
        self.kind = inputs
        self.max_obs = max(d.obs_dim for d in self.domains)
        self.max_act = max(d.act_dim for d in self.domains)
        widths = (
            [self.max_obs + self.max_act]
            if inputs == "pad"
            else [d.obs_dim + d.act_dim for d in self.domains]
        )
        self.input_layers = nn.ModuleList(nn.Linear(w, hidden[0]) for w in widths)
        trunk = build_mlp(hidden[0], hidden[1:], feature_dim, activation=activation)
        self.trunk = nn.Sequential(nn.Tanh() if activation == "tanh" else nn.ReLU(), *trunk)

    def forward(self, x: torch.Tensor, a: torch.Tensor, domain: int) -> torch.Tensor:
        """Features of encoded states x `(n, obs_dim)` and actions a `(n, act_dim)` of
        `domain` (Box actions are clipped to [-1, 1])."""
        spec = self.domains[domain]
        if x.shape[1] != spec.obs_dim or a.shape[1] != spec.act_dim:
            raise ValueError(
                f"domain {domain} takes states (n, {spec.obs_dim}) and actions "
                f"(n, {spec.act_dim}), got {tuple(x.shape)} and {tuple(a.shape)}"
            )
        if not spec.discrete:
            a = a.clamp(-1.0, 1.0)
        if self.kind == "pad":
            n = len(x)
            zx = x.new_zeros(n, self.max_obs - spec.obs_dim)
            za = a.new_zeros(n, self.max_act - spec.act_dim)
            return self.trunk(self.input_layers[0](torch.cat([x, zx, a, za], dim=1)))
        return self.trunk(self.input_layers[domain](torch.cat([x, a], dim=1)))


class Generator(nn.Module):
    """G: f → an action of one domain: tanh-squashed (Box, in [-1, 1]) or a Gumbel-softmax
    relaxed one-hot (Discrete)."""

    def __init__(
        self,
        feature_dim: int,
        spec: DomainSpec,
        *,
        hidden: Sequence[int],
        tau: float,
        activation: str = "tanh",
    ) -> None:
        super().__init__()
        if not tau > 0:
            raise ValueError(f"the Gumbel-softmax temperature must be > 0, got {tau!r}")
        self.spec = spec
        self.tau = tau
        self.net = build_mlp(feature_dim, hidden, spec.act_dim, activation=activation)

    def forward(self, f: torch.Tensor, gumbel: torch.Tensor | None = None) -> torch.Tensor:
        """Actions for features f; `gumbel`: standard Gumbel noise of the output's shape
        (Discrete only; None: the noiseless softmax)."""
        out = self.net(f)
        if not self.spec.discrete:
            return torch.tanh(out)
        if gumbel is not None:
            out = out + gumbel
        return torch.softmax(out / self.tau, dim=1)


def aligned_steps(
    t: np.ndarray, *, expert_horizon: int, learner_horizon: int, pairing: str
) -> tuple[np.ndarray, np.ndarray]:
    """The learner step index paired with each expert step index `t`, and which rows are
    kept.

    - "normalized": by normalized time, t_L = ⌊t · H_L / H_E⌋ (every row kept);
    - "cut": t_L = t, rows with t ≥ min(H_E, H_L) dropped.
    """
    t = np.asarray(t, np.int64)
    if pairing == "normalized":
        t_l = (t * learner_horizon) // expert_horizon
        return np.minimum(t_l, learner_horizon - 1), np.ones(len(t), bool)
    if pairing == "cut":
        keep = t < min(expert_horizon, learner_horizon)
        return t[keep], keep
    raise ValueError(f"pairing must be one of {PAIRINGS}, got {pairing!r}")


def sample_aligned_rows(buffer: ReplayBuffer, t: np.ndarray) -> ReplaySample:
    """One row of `buffer` per entry of `t`, whose step index is that t (or the nearest
    stored one; `ReplayBuffer.sample_aligned`), in the order of `t`: one Rust call per
    distinct t (measured cheap enough: docs/agents.md, DAIL-GAN)."""
    t = np.asarray(t, np.int64)
    values, inverse, counts = np.unique(t, return_inverse=True, return_counts=True)
    parts = [buffer.sample_aligned(int(k), int(v)) for v, k in zip(values, counts, strict=True)]
    order = np.argsort(inverse, kind="stable")  # rows of each distinct t, in t's order
    fields = [np.concatenate([p[i] for p in parts]) for i in range(len(ReplaySample._fields))]
    out = [np.empty_like(f) for f in fields]
    for o, f in zip(out, fields, strict=True):
        o[order] = f
    return ReplaySample(*out)


def aligned_batch(
    demos: ReplayBuffer,
    replay: ReplayBuffer,
    *,
    batch_size: int,
    expert: DomainSpec,
    learner: DomainSpec,
    pairing: str,
    rng: np.random.Generator,
) -> tuple[ReplaySample, ReplaySample, ReplaySample, np.ndarray, np.ndarray | None]:
    """One round's rows: expert demonstration rows, learner rollout rows, the learner rows
    at the step aligned with each expert row, the mask of the aligned ones, and G's Gumbel
    noise (None for Box learner actions)."""
    e = demos.sample(batch_size)
    a = replay.sample(batch_size)
    t_l, keep = aligned_steps(
        e.t, expert_horizon=expert.horizon, learner_horizon=learner.horizon, pairing=pairing
    )
    paired = sample_aligned_rows(replay, t_l)
    gumbel = gumbel_noise(rng, len(t_l), learner.act_dim) if learner.discrete else None
    return e, a, paired, keep, gumbel


class AlignmentNetworks(nn.Module):
    """F, G and D with their Adam optimizers and the updates of Algorithm 2.

    Args:
        domains: the domains (DAIL-GAN: expert, learner; TAIL-GAN: source, target).
        learner: index of the domain G acts in.
        size: "low" or "high" (thesis Table 3.2, `SIZES`).
        inputs: "pad" or "per_domain" (see `FeatureExtractor`).
        lr: Adam learning rate of F, G and D.
        tau: Gumbel-softmax temperature of G (Discrete learner actions).

    `update` feeds each round's stats to `collapse` (a `CollapseWatch`), which warns once
    if F's features collapse to a constant.
    """

    def __init__(
        self,
        domains: Sequence[DomainSpec],
        *,
        learner: int,
        size: str,
        inputs: str,
        lr: float,
        tau: float = 1.0,
        activation: str = "tanh",
    ) -> None:
        super().__init__()
        if size not in SIZES:
            raise ValueError(f"size must be one of {tuple(SIZES)}, got {size!r}")
        s = SIZES[size]
        self.domains = tuple(domains)
        self.learner = learner
        f_dim = s["feature"][0]
        self.feature = FeatureExtractor(
            domains,
            hidden=s["feature_hidden"],
            feature_dim=f_dim,
            inputs=inputs,
            activation=activation,
        )
        self.generator = Generator(
            f_dim, self.domains[learner], hidden=s["generator"], tau=tau, activation=activation
        )
        self.disc = build_mlp(f_dim, s["disc"], 1, activation=activation)
        self.optimizers = {
            "feature": adam(self.feature.parameters(), lr=lr),
            "disc": adam(self.disc.parameters(), lr=lr),
            "generator": adam(self.generator.parameters(), lr=lr),
        }
        self.collapse = CollapseWatch()

    @property
    def device(self) -> torch.device:
        return next(self.disc.parameters()).device

    def _t(self, x: np.ndarray) -> torch.Tensor:
        t = torch.from_numpy(np.ascontiguousarray(x, np.float32))
        return t if self.device.type == "cpu" else t.to(self.device)

    # -- forwards ---------------------------------------------------------------------------

    def logits(self, x: np.ndarray, a: np.ndarray, domain: int) -> np.ndarray:
        """ℓ = D(F(x, a)) of encoded states and actions of `domain` (no gradients)."""
        with torch.no_grad():
            f = self.feature(self._t(x), self._t(a), domain)
            return self.disc(f).reshape(-1).cpu().numpy()

    def alignment_loss(
        self, f_expert: torch.Tensor, x_paired: torch.Tensor, gumbel: torch.Tensor | None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """(L_F, f_G): L_F = mean ‖f_E − F(x_L, G(f_E))‖₂ and the features f_G = F(x_L,
        G(f_E)) of the learner states paired with the expert rows."""
        a_gen = self.generator(f_expert, gumbel)
        f_gen = self.feature(x_paired, a_gen, self.learner)
        return losses.feature_distance(f_expert.contiguous(), f_gen.contiguous()), f_gen

    def _adversarial(self, f_e: torch.Tensor, f_a: torch.Tensor) -> torch.Tensor:
        le, la = self.disc(f_e).reshape(-1), self.disc(f_a).reshape(-1)
        return losses.bce_with_logits(le, torch.ones_like(le)) + losses.bce_with_logits(
            la, torch.zeros_like(la)
        )

    # -- the three updates --------------------------------------------------------------------

    def _step(self, name: str, loss: torch.Tensor, max_grad_norm: float | None) -> None:
        opt = self.optimizers[name]
        module = {"feature": self.feature, "disc": self.disc, "generator": self.generator}[name]
        self.zero_grad(set_to_none=True)
        loss.backward()
        if max_grad_norm:
            nn.utils.clip_grad_norm_(module.parameters(), max_grad_norm)
        opt.step()
        self.zero_grad(set_to_none=True)

    def feature_step(
        self,
        expert: tuple[torch.Tensor, torch.Tensor, int],
        agent: tuple[torch.Tensor, torch.Tensor, int],
        x_paired: torch.Tensor,
        f_rows: torch.Tensor,
        *,
        lam: float,
        gumbel: torch.Tensor | None,
        max_grad_norm: float | None = None,
        spread: float = 0.0,
        adversarial: bool = True,
    ) -> dict[str, float]:
        """F descends BCE(D(F(E)), 1) + BCE(D(F(L)), 0) + λ·L_F (L_F on the expert rows
        `f_rows` that have a paired learner state `x_paired`) + μ·(variance floor of the
        expert's and of the learner's features), μ = `spread`; without the BCE part when
        `adversarial` is False (the balance rule of `update`)."""
        f_e = self.feature(*expert)
        f_a = self.feature(*agent)
        adv = self._adversarial(f_e, f_a)
        l_f, _ = self.alignment_loss(f_e[f_rows], x_paired, gumbel)
        loss = (adv if adversarial else 0.0) + lam * l_f
        if spread > 0:
            loss = loss + spread * (variance_floor(f_e) + variance_floor(f_a))
        self._step("feature", loss, max_grad_norm)
        return {
            "align/feature_adv": float(adv.detach()),
            "align/L_F": float(l_f.detach()),
            "align/feature_std": float(0.5 * (f_e.std(0).mean() + f_a.std(0).mean()).detach()),
        }

    def disc_step(
        self,
        expert: tuple[torch.Tensor, torch.Tensor, int],
        agent: tuple[torch.Tensor, torch.Tensor, int],
        *,
        grad_penalty: float = 0.0,
        max_grad_norm: float | None = None,
        max_accuracy: float = 1.0,
    ) -> dict[str, float]:
        """D's BCE step on the (fixed) features: expert → 1, agent → 0 (skipped above
        `max_accuracy`, as `discriminator_step`)."""
        with torch.no_grad():
            f_e, f_a = self.feature(*expert), self.feature(*agent)
        return discriminator_step(
            self.disc,
            self.optimizers["disc"],
            f_e,
            f_a,
            max_grad_norm=max_grad_norm,
            grad_penalty=grad_penalty,
            max_accuracy=max_accuracy,
        )

    def accuracy(
        self,
        expert: tuple[torch.Tensor, torch.Tensor, int],
        agent: tuple[torch.Tensor, torch.Tensor, int],
    ) -> float:
        """D's accuracy on these rows: the mean of its expert (ℓ > 0) and agent (ℓ < 0) rates."""
        with torch.no_grad():
            le = self.disc(self.feature(*expert)).reshape(-1)
            la = self.disc(self.feature(*agent)).reshape(-1)
            return 0.5 * float((le > 0).float().mean() + (la < 0).float().mean())

    def generator_step(
        self,
        expert: tuple[torch.Tensor, torch.Tensor, int],
        x_paired: torch.Tensor,
        f_rows: torch.Tensor,
        *,
        lam: float,
        gumbel: torch.Tensor | None,
        max_grad_norm: float | None = None,
    ) -> dict[str, float]:
        """G descends λ·L_F + BCE(D(F(s_L, G(f_E))), 1)."""
        with torch.no_grad():
            f_e = self.feature(*expert)[f_rows]
        l_f, f_gen = self.alignment_loss(f_e, x_paired, gumbel)
        lg = self.disc(f_gen).reshape(-1)
        adv = losses.bce_with_logits(lg, torch.ones_like(lg))
        self._step("generator", lam * l_f + adv, max_grad_norm)
        return {
            "align/generator_adv": float(adv.detach()),
            "align/L_F_generator": float(l_f.detach()),
        }

    def update(
        self,
        expert: ReplaySample,
        expert_domain: int,
        agent: ReplaySample,
        paired: ReplaySample,
        keep: np.ndarray,
        *,
        lam: float,
        gumbel: np.ndarray | None,
        grad_penalty: float,
        max_grad_norm: float | None,
        spread: float = 0.0,
        max_accuracy: float = 1.0,
    ) -> dict[str, float]:
        """One round of Algorithm 2's network updates: F, then D, then G. When D's accuracy
        on the round's rows is above `max_accuracy` (`disc_max_accuracy`) D's step and the
        adversarial part of F's are skipped (G still descends its losses).

        Args:
            expert: expert rows (encoded states and actions of `expert_domain`).
            agent: learner rollout rows (D's negatives).
            paired: one learner row per kept expert row, at the aligned step index.
            keep: which expert rows have a paired learner row (`aligned_steps`).
            lam: λ, the weight of L_F.
            gumbel: Gumbel noise `(keep.sum(), act_dim)` for a Discrete learner, else None.
            spread: μ, the weight of F's variance floor (`AlignmentConfig.feature_spread`).
        """
        e = (self._t(expert.obs), self._t(expert.act), expert_domain)
        a = (self._t(agent.obs), self._t(agent.act), self.learner)
        xp = self._t(paired.obs)
        rows = torch.from_numpy(np.flatnonzero(keep)).to(self.device)
        g = None if gumbel is None else self._t(gumbel)
        balanced = max_accuracy >= 1.0 or self.accuracy(e, a) <= max_accuracy
        stats = self.feature_step(
            e,
            a,
            xp,
            rows,
            lam=lam,
            gumbel=g,
            max_grad_norm=max_grad_norm,
            spread=spread,
            adversarial=balanced,
        )
        stats.update(
            self.disc_step(
                e,
                a,
                grad_penalty=grad_penalty,
                max_grad_norm=max_grad_norm,
                max_accuracy=max_accuracy if balanced else -1.0,  # -1: skipped
            )
        )
        stats.update(
            self.generator_step(e, xp, rows, lam=lam, gumbel=g, max_grad_norm=max_grad_norm)
        )
        self.collapse.observe(stats)
        return stats

    # -- checkpoints --------------------------------------------------------------------------

    def full_state(self) -> dict[str, Any]:
        """Parameters and optimizer states."""
        return {
            "networks": self.state_dict(),
            "optimizers": {k: o.state_dict() for k, o in self.optimizers.items()},
        }

    def load_full_state(self, state: dict[str, Any]) -> None:
        self.load_state_dict(state["networks"])
        for k, o in self.optimizers.items():
            o.load_state_dict(state["optimizers"][k])
