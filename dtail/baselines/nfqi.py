"""Neural fitted Q iteration (Riedmiller, ECML 2005): batch RL on a task's **true reward**,
the source-task learner of the NFQI + TA-TL baseline of Table 4.3 (DESIGN §4.3).

An MLP ``Q(s, ·)`` scores a finite action set (`ActionGrid`): a Discrete space as it is, a
Box space discretized (one dimension: ``action_levels`` evenly spaced values from low to
high; several dimensions: the full per-dimension grid while it has at most
``max_grid_actions`` actions, else the *axes* set — the centre action plus each dimension
alone moved to each of its levels, the others at the centre: ``1 + d·(levels − 1)`` actions;
for Meta-World's Box(4) with 5 levels that is 17 actions: ±0.5 and ±1 along x, y, z and the
gripper, plus "stand still").

One iteration (`NFQI.train`):

1. collect ``episodes_per_iteration`` whole episodes with the ε-greedy policy of the
   current Q (ε decays linearly from ``epsilon_start`` to ``epsilon_end`` over
   ``epsilon_decay_iterations``; the first iteration also collects ``warmup_episodes``
   uniformly random ones) and append them to the dataset (at most ``max_dataset``
   transitions, oldest dropped first);
2. freeze a copy ``Q_old`` and compute every transition's target
   ``reward_scale·r + γ·(1 − terminated)·max_a' Q_old(s', a')`` — a time-limit truncation is
   *not* a termination: a truncated episode's last state is bootstrapped;
3. fit Q to those targets (Huber or squared loss) for ``epochs`` passes over the dataset:
   ``optimizer: adam`` (the default) takes Adam minibatch steps, at most ``max_updates``;
   ``optimizer: rprop`` takes one full-batch RPROP step per pass, as Riedmiller did, its
   step sizes adapted afresh in every iteration (the targets change between iterations).
   The fit starts from the previous Q (``q_init: warm``, the default) or from new random
   weights and a new optimizer (``q_init: fresh``, as fitted Q-iteration rebuilds its
   regressor each iteration; the weights depend on the seed and the iteration only).

Observations are standardized with the mean and standard deviation of the data of the first
fit (then frozen, saved in the checkpoint). Every episode starts with a reset seeded from
the model's own numpy generator and is collected to its end, so a checkpoint needs no env
state: training N iterations, saving, loading and training M more gives the same network,
bit for bit, as N + M iterations in one go.
"""

from __future__ import annotations

import copy
import itertools
import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import torch
from torch import nn

from dtail.agents.core import as_task_ref
from dtail.agents.core.base import check_agent_seed
from dtail.agents.core.checkpoint import read_checkpoint, require_keys, restoring, write_checkpoint
from dtail.agents.core.config import ConfigDict
from dtail.agents.core.networks import build_mlp

__all__ = ["NFQI", "ActionGrid", "NFQIConfig", "discretization_problem"]

_FORMAT = "dtail.NFQI"
_MULTI_DIM = ("auto", "grid", "axes")
_SELECTIONS = ("final", "best_return", "best_window")
_OPTIMIZERS = ("adam", "rprop")
_Q_INITS = ("warm", "fresh")


def discretization_problem(space: gym.Space[Any]) -> str | None:
    """Why NFQI cannot act in action space `space` (None when it can): it needs a Discrete
    space or a 1-D Box with finite bounds."""
    if isinstance(space, gym.spaces.Discrete):
        return None
    if isinstance(space, gym.spaces.Box):
        if len(space.shape) != 1:
            return f"its Box action space has shape {space.shape}, not a vector"
        if not (np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high))):
            return "its Box action space has infinite bounds (nothing to discretize)"
        return None
    return f"its action space {space} is neither Discrete nor a Box"


class ActionGrid:
    """The finite action set of a space (module docstring): index ↔ env action.

    Args:
        space: the env's action space (Discrete, or a 1-D finite Box).
        levels: values per Box dimension (≥ 2).
        multi_dim: ``"grid"``, ``"axes"`` or ``"auto"`` (grid while ≤ `max_grid`).
        max_grid: the largest grid ``"auto"`` builds.
    """

    def __init__(
        self, space: gym.Space[Any], *, levels: int = 5, multi_dim: str = "auto", max_grid: int = 64
    ) -> None:
        why = discretization_problem(space)
        if why is not None:
            raise ValueError(f"NFQI cannot discretize this action space: {why}")
        self.space = space
        self.discrete = isinstance(space, gym.spaces.Discrete)
        if self.discrete:
            n = int(space.n)  # type: ignore[attr-defined]
            self.actions = np.arange(n, dtype=np.float32)[:, None]
            self.kind = "discrete"
            return
        low = np.asarray(space.low, dtype=np.float64)  # type: ignore[attr-defined]
        high = np.asarray(space.high, dtype=np.float64)  # type: ignore[attr-defined]
        d = len(low)
        values = [np.linspace(low[i], high[i], levels) for i in range(d)]
        kind = multi_dim
        if kind == "auto":
            kind = "grid" if levels**d <= max_grid else "axes"
        if kind == "grid":
            acts = np.array(list(itertools.product(*values)))
        else:
            centre = (low + high) / 2
            rows = [centre]
            for i in range(d):
                for v in values[i]:
                    if not np.isclose(v, centre[i]):
                        row = centre.copy()
                        row[i] = v
                        rows.append(row)
            acts = np.array(rows)
        self.actions = acts.astype(np.float32)
        self.kind = kind

    @property
    def n(self) -> int:
        """Number of actions."""
        return len(self.actions)

    def to_env(self, index: int) -> Any:
        """The env action of `index` (an int for Discrete, a float32 vector for Box)."""
        if self.discrete:
            return int(index)
        return self.actions[int(index)].copy()

    def nearest(self, action: Any) -> int:
        """The index of the set's action closest to env action `action` (Euclidean)."""
        if self.discrete:
            return int(np.asarray(action).reshape(()))
        a = np.asarray(action, dtype=np.float32).reshape(-1)
        return int(np.argmin(((self.actions - a) ** 2).sum(1)))

    def features(self, indices: np.ndarray) -> np.ndarray:
        """Per index, the action as model input: one-hot for Discrete, the vector for Box."""
        indices = np.asarray(indices, dtype=np.int64)
        if self.discrete:
            return np.eye(self.n, dtype=np.float32)[indices]
        return self.actions[indices]


@dataclass
class NFQIConfig(ConfigDict):
    """Hyper-parameters of `NFQI` (module docstring)."""

    _label: ClassVar[str] = "NFQI"

    q_hidden: tuple[int, ...] = (64, 64)
    """Hidden layers of Q."""
    activation: str = "relu"
    """Hidden activation: relu or tanh."""
    gamma: float = 0.97
    """Discount."""
    lr: float = 1e-3
    """Adam's learning rate; with ``optimizer: rprop``, RPROP's initial step size."""
    optimizer: str = "adam"
    """How Q is fitted in an iteration: ``adam`` (minibatches of `batch_size`, at most
    `max_updates` steps) or ``rprop`` (Riedmiller's: one full-batch step per epoch, the step
    sizes reset at each iteration)."""
    q_init: str = "warm"
    """Where each iteration's fit starts: ``warm`` (from the previous iteration's Q) or
    ``fresh`` (from new random weights, drawn from the seed and the iteration, and a new
    optimizer; the targets still come from the previous Q), as fitted Q-iteration rebuilds
    its regressor every iteration."""
    batch_size: int = 256
    """Transitions per minibatch."""
    epochs: int = 50
    """Passes over the dataset per iteration (K)."""
    max_updates: int = 500
    """At most this many minibatch steps per iteration (adam)."""
    loss: str = "huber"
    """Regression loss: huber or mse."""
    reward_scale: float = 1.0
    """Rewards are multiplied by this in the targets (Q's scale)."""
    episodes_per_iteration: int = 2
    """Episodes collected per iteration."""
    warmup_episodes: int = 5
    """Uniformly random episodes collected in the first iteration."""
    max_episode_steps: int = 0
    """Episode length cap during collection (0: the env's own horizon); a capped episode
    counts as truncated."""
    epsilon_start: float = 1.0
    """ε of the first iteration."""
    epsilon_end: float = 0.05
    """ε after `epsilon_decay_iterations` (and of ``predict(deterministic=False)``)."""
    epsilon_decay_iterations: int = 30
    """Iterations of the linear ε decay."""
    max_dataset: int = 200_000
    """Most transitions kept (oldest dropped)."""
    action_levels: int = 5
    """Values per Box action dimension."""
    multi_dim: str = "auto"
    """Multi-dimensional Box: grid, axes or auto (grid while ≤ max_grid_actions)."""
    max_grid_actions: int = 64
    """The largest grid "auto" builds."""
    obs_clip: float = 10.0
    """Standardized observations are clipped to ±obs_clip."""
    selection: str = "final"
    """The policy `predict` uses: ``final`` (the last Q); ``best_return`` (the Q that
    collected the iteration of highest mean return among those run with ε = epsilon_end and
    no guide — its own near-greedy episodes; the latest on ties); ``best_window`` (the Q that
    collected the last of `selection_window` consecutive such iterations of highest mean
    return: a moving average, less at the mercy of one lucky pair of episodes). Training
    episodes only: no evaluation episode is ever consulted."""
    selection_window: int = 5
    """Iterations in ``best_window``'s moving average."""

    def _value_problems(self, skip: set[str]) -> list[str]:
        out = []
        if "activation" not in skip and self.activation not in ("relu", "tanh"):
            out.append(f"activation must be relu or tanh, got {self.activation!r}")
        if "loss" not in skip and self.loss not in ("huber", "mse"):
            out.append(f"loss must be huber or mse, got {self.loss!r}")
        if "selection" not in skip and self.selection not in _SELECTIONS:
            out.append(f"selection must be one of {_SELECTIONS}, got {self.selection!r}")
        if "optimizer" not in skip and self.optimizer not in _OPTIMIZERS:
            out.append(f"optimizer must be one of {_OPTIMIZERS}, got {self.optimizer!r}")
        if "q_init" not in skip and self.q_init not in _Q_INITS:
            out.append(f"q_init must be one of {_Q_INITS}, got {self.q_init!r}")
        if "multi_dim" not in skip and self.multi_dim not in _MULTI_DIM:
            out.append(f"multi_dim must be one of {_MULTI_DIM}, got {self.multi_dim!r}")
        for name in (
            "batch_size",
            "epochs",
            "max_updates",
            "episodes_per_iteration",
            "epsilon_decay_iterations",
            "max_dataset",
            "max_grid_actions",
            "selection_window",
        ):
            v = getattr(self, name)
            if name not in skip and v <= 0:
                out.append(f"{name} must be a positive int, got {v!r}")
        for name in ("warmup_episodes", "max_episode_steps"):
            if name not in skip and getattr(self, name) < 0:
                out.append(f"{name} must be >= 0, got {getattr(self, name)!r}")
        if "action_levels" not in skip and self.action_levels < 2:
            out.append(f"action_levels must be >= 2, got {self.action_levels!r}")
        if "gamma" not in skip and not 0 <= self.gamma < 1:
            out.append(f"gamma must be in [0, 1), got {self.gamma!r}")
        for name in ("lr", "reward_scale", "obs_clip"):
            if name not in skip and not getattr(self, name) > 0:
                out.append(f"{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("epsilon_start", "epsilon_end"):
            if name not in skip and not 0 <= getattr(self, name) <= 1:
                out.append(f"{name} must be in [0, 1], got {getattr(self, name)!r}")
        return out


def bellman_targets(
    q_next: torch.Tensor,
    rewards: torch.Tensor,
    terminated: torch.Tensor,
    *,
    gamma: float,
    reward_scale: float = 1.0,
) -> torch.Tensor:
    """``reward_scale·r + γ·(1 − terminated)·max_a' q_next[:, a']``: only a true termination
    stops the bootstrap (a truncated transition has ``terminated`` False)."""
    return reward_scale * rewards + gamma * (1.0 - terminated.float()) * q_next.max(1).values


class _Data:
    """The growing transition dataset (numpy arrays; FIFO at `limit`)."""

    KEYS = ("obs", "act", "rew", "next_obs", "terminated")

    def __init__(self, n_obs: int, limit: int) -> None:
        self.limit = limit
        self.obs = np.zeros((0, n_obs), np.float32)
        self.act = np.zeros((0,), np.int64)
        self.rew = np.zeros((0,), np.float32)
        self.next_obs = np.zeros((0, n_obs), np.float32)
        self.terminated = np.zeros((0,), bool)

    def __len__(self) -> int:
        return len(self.act)

    def extend(self, rows: Mapping[str, np.ndarray]) -> None:
        for k in self.KEYS:
            setattr(self, k, np.concatenate([getattr(self, k), rows[k]])[-self.limit :])

    def state(self) -> dict[str, torch.Tensor]:
        # tensors, not arrays: an empty numpy array pickles through `bytes`, which the
        # safe checkpoint loader refuses
        return {k: torch.from_numpy(getattr(self, k).copy()) for k in self.KEYS}

    def restore(self, state: Mapping[str, Any]) -> None:
        for k in self.KEYS:
            value = state[k]
            arr = value.numpy() if isinstance(value, torch.Tensor) else np.asarray(value)
            setattr(self, k, arr.copy())


class NFQI:
    """Neural fitted Q iteration on the true reward of a task (module docstring).

    Args:
        task: a dtail env name or ``{"name": ..., "physics": {...}}``.
        config: `NFQIConfig` or a mapping; None: defaults.
        seed: seeds Q's initialization, exploration, minibatches and episode resets.

    Attributes:
        grid: the `ActionGrid` Q scores.
        iterations: iterations trained. ``env_steps``: transitions collected.
        history: per iteration, ``{"epsilon", "episodes", "mean_return", "td_error",
            "loss", "dataset"}`` (``td_error``: mean |Q(s, a) − target| before the fit).
    """

    def __init__(
        self,
        task: Any,
        *,
        config: NFQIConfig | Mapping[str, Any] | None = None,
        seed: int = 0,
    ) -> None:
        if isinstance(config, Mapping):
            config = NFQIConfig.from_dict(config)
        self.config = c = config or NFQIConfig()
        self.seed = seed = check_agent_seed(seed)
        self.ref = as_task_ref(task)
        if self.ref.env is not None:
            raise TypeError("NFQI takes a dtail task name or {'name', 'physics'}, not an env")
        self.env = self.ref.make(seed=seed)
        space = self.env.observation_space
        if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1:
            raise ValueError(f"NFQI needs vector observations; {self.ref.name} has {space}")
        self.n_obs = int(space.shape[0])
        try:
            self.grid = ActionGrid(
                self.env.action_space,
                levels=c.action_levels,
                multi_dim=c.multi_dim,
                max_grid=c.max_grid_actions,
            )
        except ValueError as e:
            raise ValueError(f"{self.ref.name}: {e}") from e
        torch.manual_seed(seed)
        self._rng = np.random.default_rng(seed)
        self.q = self._new_q()
        self.optimizer = self._new_optimizer()
        self.data = _Data(self.n_obs, c.max_dataset)
        self.obs_mean: np.ndarray | None = None
        self.obs_std: np.ndarray | None = None
        self.iterations = 0
        self.env_steps = 0
        self.history: list[dict[str, float]] = []
        self.wall_time_s = 0.0
        self.best: dict[str, Any] | None = None
        """``selection: best_return``: ``{"iteration", "return", "q"}`` of the policy kept."""
        self._policy_q: nn.Module | None = None

    # -- acting --------------------------------------------------------------------------

    def _norm(self, obs: np.ndarray) -> torch.Tensor:
        x = np.asarray(obs, dtype=np.float32)
        if self.obs_mean is not None and self.obs_std is not None:
            x = np.clip(
                (x - self.obs_mean) / self.obs_std, -self.config.obs_clip, self.config.obs_clip
            )
        return torch.as_tensor(x, dtype=torch.float32)

    def policy_net(self) -> nn.Module:
        """The Q network `predict` acts with (see `NFQIConfig.selection`)."""
        if self.best is None:
            return self.q
        if self._policy_q is None:
            self._policy_q = copy.deepcopy(self.q)
            self._policy_q.load_state_dict(self.best["q"])
        return self._policy_q

    def q_values(self, obs: Any, *, policy: bool = False) -> np.ndarray:
        """Q of every action of `grid`: shape ``(n,)`` for one observation, ``(B, n)`` for a
        batch; the current Q, or with `policy` the network `predict` uses."""
        x = np.asarray(obs, dtype=np.float32)
        single = x.ndim == 1
        if x.shape[-1] != self.n_obs:
            raise ValueError(
                f"{self.ref.name} observations have {self.n_obs} values, got shape {x.shape}"
            )
        with torch.no_grad():
            net = self.policy_net() if policy else self.q
            q = net(self._norm(x.reshape(-1, self.n_obs))).numpy()
        return q[0] if single else q

    def greedy_index(self, obs: Any, *, policy: bool = False) -> int:
        """The index of Q's best action at one observation (the current Q, or with `policy`
        the network `predict` uses)."""
        x = np.asarray(obs, dtype=np.float32).reshape(-1)
        return int(np.argmax(self.q_values(x, policy=policy)))

    def epsilon(self, iteration: int | None = None) -> float:
        """ε of `iteration` (default: the next one to be trained)."""
        c = self.config
        i = self.iterations if iteration is None else iteration
        frac = min(1.0, i / c.epsilon_decay_iterations)
        return c.epsilon_start + frac * (c.epsilon_end - c.epsilon_start)

    def predict(self, obs: Any, deterministic: bool = True, **_: Any) -> tuple[Any, None]:
        """SB3's ``predict``: the greedy action (or ε-greedy with ``epsilon_end`` when not
        `deterministic`) in the env's own action space; a batch of observations gives a
        batch of actions."""
        x = np.asarray(obs, dtype=np.float32)
        q = self.q_values(x.reshape(-1, self.n_obs), policy=True)
        idx = q.argmax(1)
        if not deterministic:
            explore = self._rng.random(len(idx)) < self.config.epsilon_end
            idx = np.where(explore, self._rng.integers(self.grid.n, size=len(idx)), idx)
        acts = [self.grid.to_env(i) for i in idx]
        if x.ndim == 1:
            return acts[0], None
        return (np.array(acts) if self.grid.discrete else np.stack(acts)), None

    # -- training ------------------------------------------------------------------------

    def collect(
        self,
        episodes: int,
        *,
        epsilon: float,
        guide: Callable[[np.ndarray], int] | None = None,
        guide_prob: float = 0.0,
    ) -> list[float]:
        """Collects `episodes` whole episodes into the dataset and returns their returns.
        Each step: with probability `guide_prob` the `guide`'s action index (TA-TL's
        apprentice), else ε-greedy on Q."""
        rows: dict[str, list[Any]] = {k: [] for k in _Data.KEYS}
        returns = []
        cap = self.config.max_episode_steps
        for _ in range(episodes):
            obs, _ = self.env.reset(seed=int(self._rng.integers(2**31 - 1)))
            total, steps, done = 0.0, 0, False
            while not done:
                u = self._rng.random()
                if guide is not None and u < guide_prob:
                    a = int(guide(np.asarray(obs, dtype=np.float32)))
                elif self._rng.random() < epsilon or self.obs_mean is None:
                    a = int(self._rng.integers(self.grid.n))
                else:
                    a = self.greedy_index(obs)
                nxt, r, terminated, truncated, _ = self.env.step(self.grid.to_env(a))
                steps += 1
                rows["obs"].append(np.asarray(obs, np.float32))
                rows["act"].append(a)
                rows["rew"].append(float(r))
                rows["next_obs"].append(np.asarray(nxt, np.float32))
                rows["terminated"].append(bool(terminated))
                total += float(r)
                done = bool(terminated or truncated or (cap and steps >= cap))
                obs = nxt
            returns.append(total)
            self.env_steps += steps
        self.data.extend(
            {
                "obs": np.array(rows["obs"], np.float32).reshape(-1, self.n_obs),
                "act": np.array(rows["act"], np.int64),
                "rew": np.array(rows["rew"], np.float32),
                "next_obs": np.array(rows["next_obs"], np.float32).reshape(-1, self.n_obs),
                "terminated": np.array(rows["terminated"], bool),
            }
        )
        return returns

    def _new_optimizer(self) -> torch.optim.Optimizer:
        if self.config.optimizer == "rprop":
            return torch.optim.Rprop(self.q.parameters(), lr=self.config.lr)
        return torch.optim.Adam(self.q.parameters(), lr=self.config.lr)

    def _new_q(self) -> nn.Module:
        """A Q network of this model's shape, initialized from torch's global generator."""
        c = self.config
        return build_mlp(self.n_obs, c.q_hidden, self.grid.n, activation=c.activation)

    def _reinitialize_q(self) -> None:
        """New random weights for Q (``q_init: fresh``), a function of the seed and the
        iteration only, so a resumed run draws the same ones; torch's global generator is
        left as it was."""
        draw = np.random.SeedSequence([self.seed, self.iterations]).generate_state(1)[0]
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(int(draw))
            fresh = self._new_q()
        self.q.load_state_dict(fresh.state_dict())

    def fit(self) -> dict[str, float]:
        """One fitted-Q step on the whole dataset (module docstring, steps 2–3); returns
        ``{"td_error", "loss"}``."""
        c = self.config
        if len(self.data) == 0:
            raise RuntimeError("NFQI.fit needs collected transitions (call collect first)")
        if self.obs_mean is None:
            self.obs_mean = self.data.obs.mean(0).astype(np.float32)
            self.obs_std = (self.data.obs.std(0) + 1e-3).astype(np.float32)
        x = self._norm(self.data.obs)
        x_next = self._norm(self.data.next_obs)
        a = torch.as_tensor(self.data.act)
        q_old = copy.deepcopy(self.q)
        with torch.no_grad():
            y = bellman_targets(
                q_old(x_next),
                torch.as_tensor(self.data.rew),
                torch.as_tensor(self.data.terminated),
                gamma=c.gamma,
                reward_scale=c.reward_scale,
            )
            td = float((self.q(x).gather(1, a[:, None])[:, 0] - y).abs().mean())
        loss_fn = nn.SmoothL1Loss() if c.loss == "huber" else nn.MSELoss()
        n, updates, losses = len(y), 0, []
        full_batch = c.optimizer == "rprop"  # one step per epoch, step sizes adapted afresh
        if c.q_init == "fresh":
            self._reinitialize_q()
        if full_batch or c.q_init == "fresh":
            self.optimizer = self._new_optimizer()
        for _ in range(c.epochs):
            if full_batch:
                batches: list[Any] = [slice(None)]
            else:
                perm = torch.from_numpy(self._rng.permutation(n))
                batches = [perm[b : b + c.batch_size] for b in range(0, n, c.batch_size)]
            for j in batches:
                loss = loss_fn(self.q(x[j]).gather(1, a[j, None])[:, 0], y[j])
                self.optimizer.zero_grad(set_to_none=True)
                loss.backward()
                self.optimizer.step()
                losses.append(float(loss.detach()))
                updates += 1
                if not full_batch and updates >= c.max_updates:
                    break
            if not full_batch and updates >= c.max_updates:
                break
        return {"td_error": td, "loss": float(np.mean(losses))}

    def train(
        self,
        iterations: int,
        *,
        guide: Callable[[np.ndarray], int] | None = None,
        guide_prob: Callable[[int], float] | float = 0.0,
        after_collect: Callable[[NFQI], None] | None = None,
    ) -> NFQI:
        """`iterations` NFQI iterations (collect, then fit; module docstring). `guide` /
        `guide_prob` (a probability or ``iteration → probability``) steer exploration (TA-TL);
        `after_collect(self)` runs between collecting and fitting."""
        if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations <= 0:
            raise ValueError(f"iterations must be a positive int, got {iterations!r}")
        t0 = time.perf_counter()
        for _ in range(iterations):
            eps = self.epsilon()
            p = guide_prob(self.iterations) if callable(guide_prob) else float(guide_prob)
            returns = []
            if self.iterations == 0 and self.config.warmup_episodes:
                returns += self.collect(self.config.warmup_episodes, epsilon=1.0)
            own = (
                self.config.selection != "final"
                and self.obs_mean is not None
                and p == 0.0
                and eps <= self.config.epsilon_end + 1e-12
            )
            before = copy.deepcopy(self.q.state_dict()) if own else None
            collected = self.collect(
                self.config.episodes_per_iteration, epsilon=eps, guide=guide, guide_prob=p
            )
            returns += collected
            score = None if before is None else self._selection_score(float(np.mean(collected)))
            if score is not None and (self.best is None or score >= self.best["return"]):
                self.best = {"iteration": self.iterations, "return": score, "q": before}
                self._policy_q = None
            if after_collect is not None:
                after_collect(self)
            stats = self.fit()
            self.iterations += 1
            self.history.append(
                {
                    "epsilon": eps,
                    "guide_prob": p,
                    "episodes": float(len(returns)),
                    "mean_return": float(np.mean(returns)),
                    "dataset": float(len(self.data)),
                    "own": float(before is not None),
                    **stats,
                }
            )
        self.wall_time_s += time.perf_counter() - t0
        return self

    def _selection_score(self, mean_return: float) -> float | None:
        """What `selection` ranks this own (near-greedy, unguided) iteration by: its mean
        return, or (``best_window``) the mean over it and the `selection_window` − 1 iterations
        before it when all were own ones (None until then)."""
        k = self.config.selection_window
        if self.config.selection != "best_window" or k == 1:
            return mean_return
        earlier = self.history[-(k - 1) :]
        if len(earlier) < k - 1 or not all(h.get("own", 0.0) for h in earlier):
            return None
        return float(np.mean([h["mean_return"] for h in earlier] + [mean_return]))

    # -- checkpoints ---------------------------------------------------------------------

    def state(self) -> dict[str, Any]:
        """Everything `from_state` needs (what `save` writes)."""
        return {
            "format": _FORMAT,
            "format_version": 1,
            "config": self.config.to_dict(),
            "seed": self.seed,
            "task": {"name": self.ref.name, "physics": dict(self.ref.physics or {}) or None},
            "q": self.q.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "rng": self._rng.bit_generator.state,
            "data": self.data.state(),
            "obs_norm": None
            if self.obs_mean is None
            else {"mean": self.obs_mean, "std": self.obs_std},
            "iterations": self.iterations,
            "env_steps": self.env_steps,
            "history": list(self.history),
            "wall_time_s": self.wall_time_s,
            "best": self.best,
        }

    _KEYS: ClassVar[dict[str, type | tuple[type, ...]]] = {
        "config": dict,
        "seed": int,
        "task": dict,
        "q": dict,
        "optimizer": dict,
        "rng": dict,
        "data": dict,
        "iterations": int,
        "env_steps": int,
        "history": list,
        "wall_time_s": (int, float),
    }

    @classmethod
    def from_state(cls, state: Mapping[str, Any], *, path: Any = "<state>") -> NFQI:
        """The model of a `state` dict (keys checked; a `ValueError` naming `path`)."""
        require_keys(dict(state), cls._KEYS, path=path, what="NFQI")
        torch_rng = torch.get_rng_state()
        try:
            with restoring(path, "NFQI"):
                model = cls(state["task"], config=state["config"], seed=state["seed"])
                model.q.load_state_dict(state["q"])
                model.optimizer.load_state_dict(state["optimizer"])
                model._rng.bit_generator.state = state["rng"]
                model.data.restore(state["data"])
                norm = state.get("obs_norm")
                if norm is not None:
                    model.obs_mean = np.asarray(norm["mean"], np.float32)
                    model.obs_std = np.asarray(norm["std"], np.float32)
                model.iterations = int(state["iterations"])
                model.env_steps = int(state["env_steps"])
                model.history = list(state["history"])
                model.wall_time_s = float(state["wall_time_s"])
                best = state.get("best")
                if best is not None:
                    model.best = {
                        "iteration": int(best["iteration"]),
                        "return": float(best["return"]),
                        "q": dict(best["q"]),
                    }
        finally:
            torch.set_rng_state(torch_rng)  # loading leaves the global generator as it was
        return model

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Writes the model (and its dataset) atomically."""
        return write_checkpoint(path, self.state())

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> NFQI:
        """Restores a model written by `save`; another file (e.g. a BC checkpoint) raises a
        `ValueError` naming it."""
        state = read_checkpoint(path, fmt=_FORMAT, versions=(1,), what="NFQI")
        return cls.from_state(state, path=path)

    def close(self) -> None:
        """Closes the training env."""
        self.env.close()

    def __repr__(self) -> str:
        return f"NFQI({self.ref.name}, actions={self.grid.n}, iterations={self.iterations})"
