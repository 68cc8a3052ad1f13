"""NFQI + TA-TL: Target-Apprentice transfer (Joshi & Chowdhary, ICRA 2018, "Cross-Domain
Transfer in Reinforcement Learning using Target Apprentice"), the RL-transfer baseline of
Table 4.3 (DESIGN §4.3). It uses the **true reward** of both tasks (it is RL transfer, not
imitation) and no demonstrations.

Stages, each resumable (`NFQITATL.save` / `NFQITATL.load`):

1. `train_source`: `dtail.baselines.NFQI` on the source task's reward.
2. `fit_mapping`: ``mapping_episodes`` uniformly random episodes of each task; an
   inter-task state mapping ``χ: S_T → S_S`` and its inverse ``ψ: S_S → S_T`` learnt
   **without paired data**. The paper aligns the two tasks' random-exploration transitions
   by unsupervised manifold alignment; here (our simpler, documented reading) χ and ψ are
   linear maps (``mapping_hidden: []``; an MLP otherwise) between the standardized state
   spaces, fitted with Adam to align the *transition* distributions: the kernel MMD between
   ``(χ(s_T), χ(s'_T))`` and the source's ``(s_S, s'_S)`` pairs, the same through ψ the other
   way, and a cycle term ``‖ψ(χ(s_T)) − s_T‖² + ‖χ(ψ(s_S)) − s_S‖²`` (weight
   ``cycle_weight``) that makes ψ an inverse of χ. Then two dynamics models (MLPs predicting
   the standardized state change): the source's ``f_S(s, a)`` on the source's NFQI and
   random transitions, the target's ``f_T(s, a)`` on the target's random transitions.
   ``mapping_method: uma`` learns χ and ψ the paper's way instead: linear maps through the
   shared space of an unsupervised manifold alignment of the two tasks' random states
   (`dtail.baselines.manifold_alignment`).
3. `train_target`: NFQI on the target task's true reward whose exploration follows the
   **target apprentice** with probability ``guide_start`` decaying linearly to
   ``guide_end`` over ``guide_iterations`` (the rest ε-greedy on the target's Q). The
   apprentice at ``s_T``: ``x = χ(s_T)``, the source policy's action ``a_S = π_S(x)``, the
   desired next source state ``f_S(x, a_S)``, mapped back ``y = ψ(f_S(x, a_S))``, and the
   target action whose predicted next state ``f_T(s_T, a)`` is closest to ``y`` (standardized
   target units). The model-error correction: ``f_T`` is refitted on every target
   transition collected (``model_refit_updates`` steps per iteration), and the target's Q is
   learnt from those transitions with the target's own reward, so the final policy is the
   target Q's greedy one, not the (model-limited) apprentice.

`predict` acts in the target task: the target Q's greedy action once `train_target` ran,
before that the apprentice's.
"""

from __future__ import annotations

import copy
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, cast

import numpy as np
import torch
from torch import nn

from dtail.agents.core.base import check_agent_seed
from dtail.agents.core.checkpoint import read_checkpoint, require_keys, restoring, write_checkpoint
from dtail.agents.core.config import ConfigDict
from dtail.agents.core.networks import build_mlp
from dtail.baselines.manifold_alignment import alignment_maps, manifold_alignment
from dtail.baselines.nfqi import NFQI, ActionGrid, NFQIConfig, discretization_problem

__all__ = [
    "NFQITATL",
    "StateAlignment",
    "TATLConfig",
    "fit_alignment",
    "fit_manifold_alignment",
    "tatl_config",
    "tatl_problem",
]

_FORMAT = "dtail.NFQITATL"
_BANDWIDTHS = (0.5, 1.0, 2.0, 4.0)


def tatl_problem(source: Mapping[str, Any] | str, target: Mapping[str, Any] | str) -> str | None:
    """Why NFQI + TA-TL cannot run on this pair (None when it can): both tasks need vector
    observations and actions NFQI can discretize (`dtail.baselines.nfqi.discretization_problem`)."""
    from dtail.envs import get_task

    for role, task in (("source", source), ("target", target)):
        name = str(task["name"] if isinstance(task, Mapping) else task)
        info = get_task(name).info()
        obs = info.observation_space
        if len(getattr(obs, "shape", ()) or ()) != 1:
            return f"NFQI + TA-TL needs vector observations; the {role} {name} has {obs}"
        why = discretization_problem(info.action_space)
        if why is not None:
            return f"NFQI + TA-TL cannot discretize the {role} task {name}'s actions: {why}"
    return None


@dataclass
class TATLConfig(ConfigDict):
    """Settings of `NFQITATL` (module docstring)."""

    _label: ClassVar[str] = "NFQI + TA-TL"

    source: dict[str, Any] = field(default_factory=dict)
    """`NFQIConfig` overrides of the source task's NFQI."""
    target: dict[str, Any] = field(default_factory=dict)
    """`NFQIConfig` overrides of the target task's NFQI."""
    mapping_episodes: int = 20
    """Uniformly random episodes of each task for the alignment and the models."""
    mapping_steps: int = 600
    """Adam steps of the alignment."""
    mapping_lr: float = 1e-2
    """Adam learning rate of the alignment."""
    mapping_batch: int = 128
    """Transitions of each task per alignment step."""
    mapping_hidden: tuple[int, ...] = ()
    """Hidden layers of χ and ψ (empty: linear maps)."""
    cycle_weight: float = 1.0
    """Weight of the cycle-consistency term."""
    mapping_restarts: int = 4
    """Alignment fits from fresh random maps; the lowest objective is kept."""
    mapping_method: str = "mmd"
    """How χ and ψ are learnt: ``mmd`` (ours: the transition MMD fit above) or ``uma``
    (the paper's: unsupervised manifold alignment of the random states,
    `dtail.baselines.manifold_alignment`; linear maps only)."""
    uma_points: int = 400
    """``uma``: random states of each task aligned (a uniform subsample)."""
    uma_neighbours: int = 4
    """``uma``: the k of the local patches and neighbour graphs (k! orders are compared)."""
    uma_mu: float = 1.0
    """``uma``: weight of the cross-task similarity against the within-task graphs."""
    model_hidden: tuple[int, ...] = (64, 64)
    """Hidden layers of the dynamics models."""
    model_lr: float = 1e-3
    """Adam learning rate of the dynamics models."""
    model_batch: int = 256
    """Transitions per dynamics-model step."""
    model_updates: int = 1000
    """Steps of each dynamics model's first fit."""
    model_refit_updates: int = 200
    """Steps of the target model's refit after each target iteration's collection."""
    guide_start: float = 1.0
    """Probability of the apprentice's action in the first target iteration."""
    guide_end: float = 0.0
    """... after `guide_iterations`."""
    guide_iterations: int = 20
    """Iterations of the linear decay of the apprentice's share."""

    def __post_init__(self) -> None:
        super().__post_init__()
        for role in ("source", "target"):
            if not isinstance(getattr(self, role), Mapping):
                raise ValueError(f"{role} must be a mapping of NFQI settings")
            setattr(self, role, dict(getattr(self, role)))
            NFQIConfig.from_dict(getattr(self, role))  # named errors now, not at training

    def _value_problems(self, skip: set[str]) -> list[str]:
        out = []
        for name in (
            "mapping_episodes",
            "mapping_steps",
            "mapping_restarts",
            "mapping_batch",
            "model_batch",
            "model_updates",
            "guide_iterations",
            "uma_points",
            "uma_neighbours",
        ):
            if name not in skip and getattr(self, name) <= 0:
                out.append(f"{name} must be a positive int, got {getattr(self, name)!r}")
        if "model_refit_updates" not in skip and self.model_refit_updates < 0:
            out.append(f"model_refit_updates must be >= 0, got {self.model_refit_updates!r}")
        for name in ("mapping_lr", "model_lr"):
            if name not in skip and not getattr(self, name) > 0:
                out.append(f"{name} must be > 0, got {getattr(self, name)!r}")
        if "mapping_method" not in skip and self.mapping_method not in ("mmd", "uma"):
            out.append(f"mapping_method must be 'mmd' or 'uma', got {self.mapping_method!r}")
        if (
            not skip & {"mapping_method", "mapping_hidden"}
            and self.mapping_method == "uma"
            and self.mapping_hidden
        ):
            out.append(
                "mapping_method 'uma' learns linear maps: mapping_hidden must be empty, "
                f"got {self.mapping_hidden!r}"
            )
        if "uma_neighbours" not in skip and self.uma_neighbours > 7:
            out.append(
                f"uma_neighbours must be at most 7 (k! neighbour orders are compared), "
                f"got {self.uma_neighbours!r}"
            )
        if "uma_mu" not in skip and not self.uma_mu > 0:
            out.append(f"uma_mu must be > 0, got {self.uma_mu!r}")
        if "cycle_weight" not in skip and self.cycle_weight < 0:
            out.append(f"cycle_weight must be >= 0, got {self.cycle_weight!r}")
        for name in ("guide_start", "guide_end"):
            if name not in skip and not 0 <= getattr(self, name) <= 1:
                out.append(f"{name} must be in [0, 1], got {getattr(self, name)!r}")
        return out


def tatl_config(overrides: Mapping[str, Any] | None = None) -> TATLConfig:
    """The packaged ``dtail/configs/baseline/nfqi_tatl.yaml`` with `overrides` merged over it
    (``source`` / ``target`` key by key). Bad keys or values: a `ValueError` naming them."""
    from importlib import resources

    import yaml

    text = (resources.files("dtail.configs") / "baseline" / "nfqi_tatl.yaml").read_text()
    values = dict(yaml.safe_load(text))
    if overrides is not None and not isinstance(overrides, Mapping):
        raise ValueError(f"nfqi_tatl must be null or a mapping of settings, got {overrides!r}")
    for key, value in (overrides or {}).items():
        if key in ("source", "target") and isinstance(value, Mapping):
            values[key] = {**values.get(key, {}), **value}
        else:
            values[key] = value
    return TATLConfig.from_dict(values)


def _mmd(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Squared kernel MMD (biased estimate), Gaussian kernels at `_BANDWIDTHS` (scaled by
    the feature dimension)."""
    z = torch.cat([x, y])
    d2 = torch.cdist(z, z).pow(2) / z.shape[1]
    k = cast(torch.Tensor, sum(torch.exp(-d2 / (2 * b * b)) for b in _BANDWIDTHS))
    k = k / len(_BANDWIDTHS)
    n = len(x)
    return k[:n, :n].mean() + k[n:, n:].mean() - 2 * k[:n, n:].mean()


class _Norm(nn.Module):
    """Fixed standardization of a state space (mean, std as buffers)."""

    mean: torch.Tensor
    std: torch.Tensor

    def __init__(self, n: int) -> None:
        super().__init__()
        self.register_buffer("mean", torch.zeros(n))
        self.register_buffer("std", torch.ones(n))

    def set(self, data: np.ndarray) -> None:
        self.mean.copy_(torch.as_tensor(data.mean(0), dtype=torch.float32))
        self.std.copy_(torch.as_tensor(data.std(0) + 1e-3, dtype=torch.float32))

    def fwd(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self.mean) / self.std

    def inv(self, z: torch.Tensor) -> torch.Tensor:
        return z * self.std + self.mean


class StateAlignment(nn.Module):
    """χ: target states → source states and ψ: source → target (module docstring, stage 2),
    between the two tasks' standardized state spaces."""

    def __init__(self, n_source: int, n_target: int, hidden: tuple[int, ...] = ()) -> None:
        super().__init__()
        self.norm_s, self.norm_t = _Norm(n_source), _Norm(n_target)
        self.chi_net = build_mlp(n_target, hidden, n_source, activation="tanh")
        self.psi_net = build_mlp(n_source, hidden, n_target, activation="tanh")

    def chi(self, s_t: Any) -> np.ndarray:
        """χ(s_T) in source units (numpy in, numpy out; one state or a batch)."""
        with torch.no_grad():
            x = torch.as_tensor(np.asarray(s_t, np.float32))
            return self.norm_s.inv(self.chi_net(self.norm_t.fwd(x))).numpy()

    def psi(self, s_s: Any) -> np.ndarray:
        """ψ(s_S) in target units."""
        with torch.no_grad():
            x = torch.as_tensor(np.asarray(s_s, np.float32))
            return self.norm_t.inv(self.psi_net(self.norm_s.fwd(x))).numpy()

    def loss(
        self,
        source: tuple[torch.Tensor, torch.Tensor],
        target: tuple[torch.Tensor, torch.Tensor],
        cycle_weight: float,
    ) -> torch.Tensor:
        """The alignment objective on raw (s, s') pairs of both tasks."""
        zs, zs2 = (self.norm_s.fwd(v) for v in source)
        zt, zt2 = (self.norm_t.fwd(v) for v in target)
        chi_t, chi_t2 = self.chi_net(zt), self.chi_net(zt2)
        psi_s, psi_s2 = self.psi_net(zs), self.psi_net(zs2)
        align = _mmd(torch.cat([chi_t, chi_t2], 1), torch.cat([zs, zs2], 1)) + _mmd(
            torch.cat([psi_s, psi_s2], 1), torch.cat([zt, zt2], 1)
        )
        cycle = (self.psi_net(chi_t) - zt).pow(2).mean() + (self.chi_net(psi_s) - zs).pow(2).mean()
        return align + cycle_weight * cycle


def _pairs(obs: np.ndarray, nxt: np.ndarray, idx: np.ndarray) -> tuple[torch.Tensor, ...]:
    return torch.as_tensor(obs[idx]), torch.as_tensor(nxt[idx])


def _reinit(net: nn.Module, generator: torch.Generator) -> None:
    """PyTorch's default Linear initialization, drawn from `generator`."""
    with torch.no_grad():
        for m in net.modules():
            if isinstance(m, nn.Linear):
                bound = 1.0 / np.sqrt(m.in_features)
                m.weight.uniform_(-bound, bound, generator=generator)
                m.bias.uniform_(-bound, bound, generator=generator)


def _prepare(
    alignment: StateAlignment,
    source: tuple[np.ndarray, np.ndarray],
    target: tuple[np.ndarray, np.ndarray],
    *,
    cycle_weight: float,
    min_rows: int,
) -> Callable[[], float]:
    """Checks both tasks' ``(states, next states)``, sets the alignment's norms from them
    and returns its objective on a fixed evaluation batch (≤ 256 pairs of each task)."""
    (s_obs, s_nxt), (t_obs, t_nxt) = source, target
    for name, arr in (("source", s_obs), ("target", t_obs)):
        if len(arr) < min_rows or not np.all(np.isfinite(arr)):
            raise ValueError(
                f"the {name} transitions must be ≥ {min_rows} finite rows, got {arr.shape}"
            )
    alignment.norm_s.set(np.concatenate([s_obs, s_nxt]))
    alignment.norm_t.set(np.concatenate([t_obs, t_nxt]))
    ev_s = _pairs(s_obs, s_nxt, np.arange(min(256, len(s_obs))))
    ev_t = _pairs(t_obs, t_nxt, np.arange(min(256, len(t_obs))))

    def objective() -> float:
        with torch.no_grad():
            return float(alignment.loss(ev_s, ev_t, cycle_weight))  # type: ignore[arg-type]

    return objective


def fit_alignment(
    alignment: StateAlignment,
    source: tuple[np.ndarray, np.ndarray],
    target: tuple[np.ndarray, np.ndarray],
    *,
    steps: int,
    lr: float,
    batch: int,
    cycle_weight: float,
    rng: np.random.Generator,
    restarts: int = 1,
) -> list[float]:
    """Fits `alignment` (its norms first) on unpaired ``(states, next states)`` of the
    source and the target: `restarts` fits of `steps` Adam steps from fresh random maps (the
    objective has local minima), the one with the lowest final objective kept. Returns that
    fit's objective on a fixed evaluation batch (≤ 256 pairs of each task) before, every 100
    steps and after."""
    (s_obs, s_nxt), (t_obs, t_nxt) = source, target
    objective = _prepare(alignment, source, target, cycle_weight=cycle_weight, min_rows=2)
    nets = [alignment.chi_net, alignment.psi_net]

    best: tuple[float, list[float], list[dict[str, Any]]] | None = None
    for _ in range(restarts):
        gen = torch.Generator().manual_seed(int(rng.integers(2**63 - 1)))
        for net in nets:
            _reinit(net, gen)
        curve = [objective()]
        opt = torch.optim.Adam([p for net in nets for p in net.parameters()], lr=lr)
        for step in range(steps):
            bs = _pairs(s_obs, s_nxt, rng.integers(len(s_obs), size=batch))
            bt = _pairs(t_obs, t_nxt, rng.integers(len(t_obs), size=batch))
            loss = alignment.loss(bs, bt, cycle_weight)  # type: ignore[arg-type]
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            if (step + 1) % 100 == 0:
                curve.append(objective())
        if steps % 100:
            curve.append(objective())
        if best is None or curve[-1] < best[0]:
            best = (curve[-1], curve, [copy.deepcopy(net.state_dict()) for net in nets])
    assert best is not None
    for net, state in zip(nets, best[2], strict=True):
        net.load_state_dict(state)
    return best[1]


def fit_manifold_alignment(
    alignment: StateAlignment,
    source: tuple[np.ndarray, np.ndarray],
    target: tuple[np.ndarray, np.ndarray],
    *,
    points: int,
    k: int,
    mu: float,
    cycle_weight: float,
    rng: np.random.Generator,
) -> list[float]:
    """Sets linear χ and ψ of `alignment` (its norms first, as `fit_alignment`) from
    unsupervised manifold alignment of up to `points` states of each task
    (`dtail.baselines.manifold_alignment`). Returns the alignment objective of
    `fit_alignment` on the same evaluation batch before (the maps as they were) and after,
    so both methods' fits read on one scale."""
    chi, psi = alignment.chi_net, alignment.psi_net
    if len(chi) != 1 or len(psi) != 1:
        raise ValueError(
            "manifold alignment learns linear maps: build the alignment without hidden layers"
        )
    objective = _prepare(alignment, source, target, cycle_weight=cycle_weight, min_rows=k + 1)
    s_obs, t_obs = source[0], target[0]

    def subsample(obs: np.ndarray, norm: _Norm) -> np.ndarray:
        rows = obs if len(obs) <= points else obs[rng.choice(len(obs), points, replace=False)]
        with torch.no_grad():
            return norm.fwd(torch.as_tensor(rows)).numpy()

    before = objective()
    alpha, beta = manifold_alignment(
        subsample(s_obs, alignment.norm_s), subsample(t_obs, alignment.norm_t), k=k, mu=mu
    )
    to_source, to_target = alignment_maps(alpha, beta)
    with torch.no_grad():
        for lin, m in ((chi[0], to_source), (psi[0], to_target)):
            lin.weight.copy_(torch.as_tensor(m, dtype=torch.float32))
            lin.bias.zero_()  # both state spaces are standardized
    return [before, objective()]


class _Dynamics(nn.Module):
    """``f(s, a)``: the next state, as an MLP of the standardized state and the action
    features predicting the standardized change."""

    def __init__(self, n_obs: int, grid: ActionGrid, hidden: tuple[int, ...]) -> None:
        super().__init__()
        self.grid = grid
        self.norm = _Norm(n_obs)
        n_act = grid.n if grid.discrete else grid.actions.shape[1]
        self.net = build_mlp(n_obs + n_act, hidden, n_obs, activation="relu")

    def _inputs(self, obs: torch.Tensor, act: np.ndarray) -> torch.Tensor:
        return torch.cat([self.norm.fwd(obs), torch.as_tensor(self.grid.features(act))], 1)

    def predict(self, obs: np.ndarray, act: np.ndarray) -> np.ndarray:
        """Next states of a batch of states and action indices."""
        with torch.no_grad():
            x = torch.as_tensor(np.asarray(obs, np.float32))
            dz = self.net(self._inputs(x, act))
            return self.norm.inv(self.norm.fwd(x) + dz).numpy()

    def fit(
        self,
        opt: torch.optim.Optimizer,
        data: tuple[np.ndarray, np.ndarray, np.ndarray],
        *,
        updates: int,
        batch: int,
        rng: np.random.Generator,
    ) -> float:
        """`updates` Adam steps of squared error in standardized units; the last loss."""
        obs, act, nxt = data
        x, x2 = torch.as_tensor(obs), torch.as_tensor(nxt)
        last = float("nan")
        for _ in range(updates):
            j = rng.integers(len(obs), size=batch)
            jt = torch.as_tensor(j)
            target = self.norm.fwd(x2[jt]) - self.norm.fwd(x[jt])
            loss = (self.net(self._inputs(x[jt], act[j])) - target).pow(2).mean()
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            last = float(loss.detach())
        return last


class NFQITATL:
    """NFQI on the source, then Target-Apprentice transfer to the target (module docstring).

    Args:
        source: the source task (a dtail env name or ``{"name", "physics"}``).
        target: the target task.
        config: `TATLConfig` or a mapping; None: defaults.
        seed: seeds everything (the source NFQI gets `seed`, the target's ``seed + 1``).

    Attributes:
        source_model, target_model: the two `NFQI` models.
        alignment: the `StateAlignment` (χ, ψ).
        mapping_curve: the alignment objective during `fit_mapping`.
        history: per stage, its wall time and env steps.
    """

    def __init__(
        self,
        source: Any,
        target: Any,
        *,
        config: TATLConfig | Mapping[str, Any] | None = None,
        seed: int = 0,
    ) -> None:
        if isinstance(config, Mapping):
            config = TATLConfig.from_dict(config)
        self.config = c = config or TATLConfig()
        self.seed = seed = check_agent_seed(seed)
        self.source_model = NFQI(source, config=c.source, seed=seed)
        self.target_model = NFQI(target, config=c.target, seed=(seed + 1) % 2**32)
        s, t = self.source_model, self.target_model
        torch.manual_seed((seed + 2) % 2**32)
        self._rng = np.random.default_rng([seed, 2])
        self.alignment = StateAlignment(s.n_obs, t.n_obs, c.mapping_hidden)
        self.f_source = _Dynamics(s.n_obs, s.grid, c.model_hidden)
        self.f_target = _Dynamics(t.n_obs, t.grid, c.model_hidden)
        self._opt_source = torch.optim.Adam(self.f_source.net.parameters(), lr=c.model_lr)
        self._opt_target = torch.optim.Adam(self.f_target.net.parameters(), lr=c.model_lr)
        self.mapped = False
        self.mapping_curve: list[float] = []
        self.mapping_env_steps: dict[str, int] = {"source": 0, "target": 0}
        """Steps of the random mapping episodes per task."""
        self.model_losses: dict[str, list[float]] = {"source": [], "target": []}
        self.wall_time_s: dict[str, float] = {"source": 0.0, "mapping": 0.0, "target": 0.0}

    # -- stages --------------------------------------------------------------------------

    def train_source(self, iterations: int) -> NFQITATL:
        """Stage 1: `iterations` NFQI iterations on the source task."""
        t0 = time.perf_counter()
        self.source_model.train(iterations)
        self.wall_time_s["source"] += time.perf_counter() - t0
        return self

    def _random_transitions(self, model: NFQI) -> tuple[np.ndarray, ...]:
        env, rows = model.env, []
        steps = 0
        cap = model.config.max_episode_steps
        for _ in range(self.config.mapping_episodes):
            obs, _ = env.reset(seed=int(self._rng.integers(2**31 - 1)))
            done, n = False, 0
            while not done:
                a = int(self._rng.integers(model.grid.n))
                nxt, r, term, trunc, _ = env.step(model.grid.to_env(a))
                n += 1
                rows.append(
                    (
                        np.asarray(obs, np.float32),
                        a,
                        float(r),
                        np.asarray(nxt, np.float32),
                        bool(term),
                    )
                )
                done = bool(term or trunc or (cap and n >= cap))
                obs = nxt
            steps += n
        self.mapping_env_steps["source" if model is self.source_model else "target"] = steps
        cols = [np.array(v) for v in zip(*rows, strict=True)]
        types = (np.float32, np.int64, np.float32, np.float32, bool)
        return tuple(col.astype(t) for col, t in zip(cols, types, strict=True))

    def fit_mapping(self) -> NFQITATL:
        """Stage 2 (module docstring): random-exploration episodes of both tasks, the state
        alignment χ / ψ and the two dynamics models. The target's random transitions join
        the target NFQI's dataset (they are target experience with its true reward)."""
        if self.source_model.iterations == 0:
            raise RuntimeError("fit_mapping needs a source policy: call train_source first")
        if self.mapped:
            raise RuntimeError("the mapping is already fitted")
        c = self.config
        t0 = time.perf_counter()
        s_obs, s_act, _, s_nxt, _ = self._random_transitions(self.source_model)
        t_obs, t_act, t_rew, t_nxt, t_term = self._random_transitions(self.target_model)
        if c.mapping_method == "uma":
            self.mapping_curve = fit_manifold_alignment(
                self.alignment,
                (s_obs, s_nxt),
                (t_obs, t_nxt),
                points=c.uma_points,
                k=c.uma_neighbours,
                mu=c.uma_mu,
                cycle_weight=c.cycle_weight,
                rng=self._rng,
            )
        else:
            self.mapping_curve = fit_alignment(
                self.alignment,
                (s_obs, s_nxt),
                (t_obs, t_nxt),
                steps=c.mapping_steps,
                lr=c.mapping_lr,
                batch=c.mapping_batch,
                cycle_weight=c.cycle_weight,
                rng=self._rng,
                restarts=c.mapping_restarts,
            )
        src = self.source_model.data
        s_data = (
            np.concatenate([s_obs, src.obs]),
            np.concatenate([s_act, src.act]),
            np.concatenate([s_nxt, src.next_obs]),
        )
        self.f_source.norm.set(s_data[0])
        self.f_target.norm.set(t_obs)
        for role, dyn, opt, data in (
            ("source", self.f_source, self._opt_source, s_data),
            ("target", self.f_target, self._opt_target, (t_obs, t_act, t_nxt)),
        ):
            self.model_losses[role].append(
                dyn.fit(opt, data, updates=c.model_updates, batch=c.model_batch, rng=self._rng)
            )
        tgt = self.target_model
        tgt.data.extend(
            {"obs": t_obs, "act": t_act, "rew": t_rew, "next_obs": t_nxt, "terminated": t_term}
        )
        tgt.env_steps += len(t_obs)
        self.mapped = True
        self.wall_time_s["mapping"] += time.perf_counter() - t0
        return self

    def apprentice_index(self, obs: Any) -> int:
        """The target apprentice's action index at target state `obs` (module docstring)."""
        if not self.mapped:
            raise RuntimeError("the apprentice needs the mapping: call fit_mapping first")
        s_t = np.asarray(obs, np.float32).reshape(1, -1)
        x = self.alignment.chi(s_t)
        a_s = self.source_model.greedy_index(x[0], policy=True)
        desired = self.alignment.psi(self.f_source.predict(x, np.array([a_s])))
        n = self.target_model.grid.n
        pred = self.f_target.predict(np.repeat(s_t, n, 0), np.arange(n))
        norm = self.f_target.norm
        with torch.no_grad():
            d = (norm.fwd(torch.as_tensor(pred)) - norm.fwd(torch.as_tensor(desired))).pow(2)
        return int(torch.argmin(d.sum(1)))

    def guide_prob(self, iteration: int) -> float:
        """The apprentice's share of the exploration in target iteration `iteration`."""
        c = self.config
        frac = min(1.0, iteration / c.guide_iterations)
        return c.guide_start + frac * (c.guide_end - c.guide_start)

    def _refit_target_model(self, model: NFQI) -> None:
        c = self.config
        if c.model_refit_updates:
            d = model.data
            self.model_losses["target"].append(
                self.f_target.fit(
                    self._opt_target,
                    (d.obs, d.act, d.next_obs),
                    updates=c.model_refit_updates,
                    batch=c.model_batch,
                    rng=self._rng,
                )
            )

    def train_target(self, iterations: int) -> NFQITATL:
        """Stage 3: `iterations` NFQI iterations on the target task, exploring with the
        apprentice (module docstring); the target model is refitted after each collection."""
        if not self.mapped:
            raise RuntimeError("train_target needs the mapping: call fit_mapping first")
        t0 = time.perf_counter()
        self.target_model.train(
            iterations,
            guide=self.apprentice_index,
            guide_prob=self.guide_prob,
            after_collect=self._refit_target_model,
        )
        self.wall_time_s["target"] += time.perf_counter() - t0
        return self

    # -- acting --------------------------------------------------------------------------

    def predict(self, obs: Any, deterministic: bool = True, **_: Any) -> tuple[Any, None]:
        """SB3's ``predict`` in the target task: the target Q's action once `train_target`
        ran, else the apprentice's (one observation or a batch)."""
        if self.target_model.iterations > 0:
            return self.target_model.predict(obs, deterministic=deterministic)
        x = np.asarray(obs, np.float32)
        grid = self.target_model.grid
        acts = [grid.to_env(self.apprentice_index(o)) for o in x.reshape(-1, x.shape[-1])]
        if x.ndim == 1:
            return acts[0], None
        return (np.array(acts) if grid.discrete else np.stack(acts)), None

    @property
    def env_steps(self) -> dict[str, int]:
        """Env steps per task, the random mapping episodes included."""
        return {
            "source": self.source_model.env_steps + self.mapping_env_steps["source"],
            "target": self.target_model.env_steps,  # its dataset holds its mapping episodes
        }

    # -- checkpoints ---------------------------------------------------------------------

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Writes every stage's state atomically."""
        return write_checkpoint(
            path,
            {
                "format": _FORMAT,
                "format_version": 1,
                "config": self.config.to_dict(),
                "seed": self.seed,
                "source": self.source_model.state(),
                "target": self.target_model.state(),
                "alignment": self.alignment.state_dict(),
                "f_source": self.f_source.state_dict(),
                "f_target": self.f_target.state_dict(),
                "opt_source": self._opt_source.state_dict(),
                "opt_target": self._opt_target.state_dict(),
                "rng": self._rng.bit_generator.state,
                "mapped": self.mapped,
                "mapping_curve": list(self.mapping_curve),
                "mapping_env_steps": dict(self.mapping_env_steps),
                "model_losses": {k: list(v) for k, v in self.model_losses.items()},
                "wall_time_s": dict(self.wall_time_s),
            },
        )

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> NFQITATL:
        """Restores a model written by `save`; another file (e.g. an NFQI or BC checkpoint)
        raises a `ValueError` naming it."""
        state = read_checkpoint(path, fmt=_FORMAT, versions=(1,), what="NFQITATL")
        keys: dict[str, type | tuple[type, ...]] = {
            "config": dict,
            "seed": int,
            "source": dict,
            "target": dict,
            "alignment": dict,
            "f_source": dict,
            "f_target": dict,
            "opt_source": dict,
            "opt_target": dict,
            "rng": dict,
            "mapped": bool,
            "mapping_curve": list,
            "mapping_env_steps": dict,
            "model_losses": dict,
            "wall_time_s": dict,
        }
        require_keys(state, keys, path=path, what="NFQITATL")
        torch_rng = torch.get_rng_state()
        try:
            with restoring(path, "NFQITATL"):
                s, t = state["source"], state["target"]
                model = cls(s["task"], t["task"], config=state["config"], seed=state["seed"])
                model.source_model = NFQI.from_state(s, path=path)
                model.target_model = NFQI.from_state(t, path=path)
                model.alignment.load_state_dict(state["alignment"])
                model.f_source.load_state_dict(state["f_source"])
                model.f_target.load_state_dict(state["f_target"])
                model._opt_source.load_state_dict(state["opt_source"])
                model._opt_target.load_state_dict(state["opt_target"])
                model._rng.bit_generator.state = state["rng"]
                model.mapped = bool(state["mapped"])
                model.mapping_curve = list(state["mapping_curve"])
                model.mapping_env_steps = {k: int(v) for k, v in state["mapping_env_steps"].items()}
                model.model_losses = {k: list(v) for k, v in state["model_losses"].items()}
                model.wall_time_s = {k: float(v) for k, v in state["wall_time_s"].items()}
        finally:
            torch.set_rng_state(torch_rng)
        return model

    def close(self) -> None:
        """Closes both tasks' envs."""
        self.source_model.close()
        self.target_model.close()

    def __repr__(self) -> str:
        return (
            f"NFQITATL({self.source_model.ref.name} → {self.target_model.ref.name}, "
            f"source iterations={self.source_model.iterations}, mapped={self.mapped}, "
            f"target iterations={self.target_model.iterations})"
        )
