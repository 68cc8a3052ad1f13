"""The agents' policy over zero-padded tasks: an embedding E: s → z shared by every task,
an action generator G: z → a (one for all tasks, or one per task), a learned log σ per task
(Box actions: π(a|s) = N(G(E(s)), σ), masked to the task's real action dimensions) or a
categorical head (Discrete actions: logits G(E(s)), padding masked out), and a critic
V(s ⊕ one-hot(task)).

Rollouts and evaluation run the forward in Rust (`dtail.features.mlp_forward`, on the
modules' own parameter memory); the updates run it in torch.
"""

from __future__ import annotations

import copy
import math
import numbers
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from torch import nn

from dtail.agents.core.networks import build_mlp, grow_linear_out, remap_linear_inputs
from dtail.features import mlp_forward

if TYPE_CHECKING:
    from dtail.agents.core.tasks import TaskSet

__all__ = ["Policy", "PolicyPredictor"]

_LOG_2PI = math.log(2 * math.pi)
Dist = tuple[torch.Tensor, ...]


class Policy(nn.Module):
    """Padded Gaussian / categorical policy with a critic (see the module docstring).

    Args:
        n_obs, n_act: padded state and action sizes.
        embedding_dim, embedding_hidden: E's output size and hidden layers.
        generator_hidden: G's hidden layers.
        critic_hidden: the critic's hidden layers.
        activation: "tanh" or "relu".
        log_std_init: initial log σ (Box actions).
        task_heads: one G per task (a new task's G starts as a copy of the latest task's).
        discrete: categorical actions (one-hot, padded) instead of Gaussian ones.
    """

    def __init__(
        self,
        *,
        n_obs: int,
        n_act: int,
        embedding_dim: int,
        embedding_hidden: Sequence[int],
        generator_hidden: Sequence[int],
        critic_hidden: Sequence[int],
        activation: str,
        log_std_init: float,
        task_heads: bool,
        discrete: bool,
    ) -> None:
        super().__init__()
        for what, sizes in (
            ("embedding_hidden", embedding_hidden),
            ("generator_hidden", generator_hidden),
            ("critic_hidden", critic_hidden),
        ):
            if not all(_positive_int(h) for h in sizes):
                raise ValueError(
                    f"{what} must be a list of positive integers (layer sizes), got {list(sizes)!r}"
                )
        if not _positive_int(embedding_dim):
            raise ValueError(f"embedding_dim must be a positive int, got {embedding_dim!r}")
        self.task_heads = task_heads
        self.discrete = discrete
        self.log_std_init = log_std_init
        self.embedding = build_mlp(n_obs, embedding_hidden, embedding_dim, activation=activation)
        generator = build_mlp(embedding_dim, generator_hidden, n_act, activation=activation)
        self.generators = nn.ModuleList([generator])
        # one σ per task: a new task explores from log_std_init, whatever the source converged to
        self.log_std = nn.Parameter(torch.full((1, n_act), log_std_init))
        self.critic = build_mlp(n_obs + 1, critic_hidden, 1, activation=activation)
        _small_actions(generator)

    # -- structure ------------------------------------------------------------------------

    @property
    def n_tasks(self) -> int:
        return int(self.log_std.shape[0])

    def head(self, c: int) -> nn.Sequential:
        """Task c's generator: its own with `task_heads`, else the shared one."""
        return self.generators[c] if self.task_heads else self.generators[0]

    def actor_parameters(self) -> list[nn.Parameter]:
        """E, every G and log σ (what TRPO's natural gradient moves)."""
        return [*self.embedding.parameters(), *self.generators.parameters(), self.log_std]

    def ordered_parameters(self) -> list[nn.Parameter]:
        """The actor's parameters, then the critic's (the learners' optimizer order)."""
        return [*self.actor_parameters(), *self.critic.parameters()]

    def grow(self, old_obs: int, old_act: int, n_obs: int, n_act: int) -> None:
        """Adds one task and widens the networks to the new padded sizes; new inputs get
        zero weights, so the known tasks' actions and values are unchanged."""
        old_n = self.n_tasks
        # E: states grow at the end; G and σ: actions grow at the end.
        remap_linear_inputs(self.embedding, n_obs, list(range(old_obs)))
        for g in self.generators:
            grow_linear_out(g, n_act)
        if self.task_heads:
            self.generators.append(copy.deepcopy(self.generators[-1]))
        device = self.log_std.device
        with torch.no_grad():
            log_std = torch.full((old_n + 1, n_act), self.log_std_init, device=device)
            log_std[:old_n, :old_act] = self.log_std.detach()
        self.log_std = nn.Parameter(log_std)
        # critic input: state ⊕ one-hot(task)
        remap_linear_inputs(
            self.critic,
            n_obs + old_n + 1,
            list(range(old_obs)) + [n_obs + k for k in range(old_n)],
        )

    def reset_head(self, c: int, *, seed: int) -> None:
        """Re-initializes task c's G (`task_heads` only) as a new network is, from `seed`
        (PyTorch's default initialization, drawn on the CPU, then the small initial actions),
        in place of the copy of the latest task's G that `grow` gave it."""
        if not self.task_heads:
            raise ValueError("reset_head needs task_heads (one G per task)")
        head = self.generators[c]
        device = head[-1].weight.device
        fresh = copy.deepcopy(head).cpu()
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            for layer in fresh:
                if isinstance(layer, nn.Linear):
                    layer.reset_parameters()
        _small_actions(fresh)
        self.generators[c] = fresh.to(device)

    def embedding_cosine(self, x: torch.Tensor) -> float:
        """Mean pairwise cosine of E over the states x (see `DTAILGAN.embedding_cosine`)."""
        with torch.no_grad():
            u = nn.functional.normalize(self.embedding(x), dim=1)
            n, total = len(u), u.sum(0)
            return float((total @ total - n) / max(n * (n - 1), 1))

    # -- NumPy forwards (rollouts, evaluation, reward labelling) --------------------------

    def critic_inputs(self, x: np.ndarray, c: int) -> np.ndarray:
        onehot = np.zeros((len(x), self.n_tasks), np.float32)
        onehot[:, c] = 1.0
        return np.concatenate([x, onehot], axis=1)

    def mean_actions(self, x: np.ndarray, c: int) -> np.ndarray:
        """G(E(x)): Gaussian means, or logits (Discrete)."""
        return mlp_forward(mlp_forward(x, self.embedding), self.head(c))

    def value(self, x: np.ndarray, c: int) -> np.ndarray:
        return mlp_forward(self.critic_inputs(x, c), self.critic).reshape(-1)

    def deterministic_actions(self, x: np.ndarray, c: int, mask: torch.Tensor) -> np.ndarray:
        """The mean (Box) or the one-hot of the most likely action (Discrete)."""
        out = self.mean_actions(x, c)
        if not self.discrete:
            return out
        return _one_hot(np.argmax(_masked_logits_np(out, mask), axis=1), out.shape[1])

    def noise(self, rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
        """What `act` draws for `shape` rows (each of the padded action width): standard
        normals (Box) or uniforms for the Gumbel-max trick (Discrete). A rollout draws every
        step's at once; the generator yields the same numbers as step by step."""
        full = (*shape, int(self.log_std.shape[1]))
        if self.discrete:
            return _uniforms(rng, full)
        return rng.standard_normal(full).astype(np.float32)

    def act(
        self, x: np.ndarray, c: int, mask: torch.Tensor, rng: np.random.Generator
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Sampled actions, their log-probabilities and the values of inputs x."""
        return self.act_with(x, self.noise(rng, (len(x),)), c=c, mask=mask)

    def act_with(
        self, x: np.ndarray, noise: np.ndarray, *, c: int, mask: torch.Tensor
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`act` with the noise given (`noise`): the form a rollout's `Actor` binds."""
        out = self.mean_actions(x, c)
        m = mask.numpy()
        if self.discrete:
            logits = _masked_logits_np(out, mask)
            idx = _gumbel_argmax(logits, noise)
            log_p = logits - _logsumexp(logits)
            lp = log_p[np.arange(len(idx)), idx].astype(np.float32)
            return _one_hot(idx, out.shape[1]), lp, self.value(x, c)
        std = np.exp(self.log_std.detach().cpu().numpy()[c])
        a = out + std * noise
        log_prob = (
            ((-0.5 * noise**2 - np.log(std) - 0.5 * _LOG_2PI) * m).sum(axis=1).astype(np.float32)
        )
        return a, log_prob, self.value(x, c)

    def sample_like(
        self, mean: np.ndarray, c: int, mask: torch.Tensor, rng: np.random.Generator
    ) -> np.ndarray:
        """A stochastic action around `mean_actions` output (what `predict` samples)."""
        if self.discrete:
            idx = _gumbel_argmax(_masked_logits_np(mean, mask), _uniforms(rng, mean.shape))
            return _one_hot(idx, mean.shape[1])
        std = np.exp(self.log_std.detach().cpu().numpy()[c])
        return mean + std * rng.standard_normal(mean.shape).astype(np.float32)

    def predict(
        self,
        tasks: TaskSet,
        observation: Any,
        task: Any,
        *,
        deterministic: bool,
        rng: np.random.Generator,
    ) -> np.ndarray:
        """Env actions for native observations of `task` (one observation → one action,
        a batch → a batch); a wrong observation size or a NaN / infinite value raises
        `ValueError`."""
        c = tasks.index(task)
        s = tasks[c]
        try:
            obs = np.asarray(observation, np.float32)
        except (TypeError, ValueError) as e:
            raise ValueError(f"observation must be an array of numbers: {e}") from e
        single = obs.ndim == 1
        if obs.ndim == 0 or obs.shape[-1] != s.obs_dim:
            raise ValueError(
                f"observation of task {s.ref.name!r} must have {s.obs_dim} values, "
                f"got shape {obs.shape}"
            )
        finite = np.isfinite(obs)
        if not finite.all():
            bad = tuple(int(i) for i in np.argwhere(~finite)[0])
            raise ValueError(
                f"observation of task {s.ref.name!r} holds a non-finite value ({obs[bad]} at "
                f"index {bad}); predict takes finite observations only"
            )
        a = self.mean_actions(tasks.encode(obs.reshape(-1, s.obs_dim), c), c)
        if not deterministic:
            a = self.sample_like(a, c, tasks.masks[c], rng)
        env_a = s.env_actions(a)
        return env_a[0] if single else env_a

    # -- torch: distributions for the learners --------------------------------------------

    def distribution(self, x: torch.Tensor, c: int, mask: torch.Tensor) -> Dist:
        """(mean, log σ) for Box actions, (masked logits,) for Discrete ones."""
        out = self.head(c)(self.embedding(x))
        if self.discrete:
            return (out.masked_fill(mask.to(out.device) == 0, -1e9),)
        return out, self.log_std[c]

    def log_prob(self, dist: Dist, a: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        if self.discrete:
            return (torch.log_softmax(dist[0], dim=1) * a).sum(dim=1)
        mean, log_std = dist
        z = (a - mean) / log_std.exp()
        return ((-0.5 * z.pow(2) - log_std - 0.5 * _LOG_2PI) * mask.to(z.device)).sum(dim=1)

    def entropy(self, dist: Dist, mask: torch.Tensor, n: int) -> torch.Tensor:
        if self.discrete:
            log_p = torch.log_softmax(dist[0], dim=1)
            return -(log_p.exp() * log_p).sum(dim=1)
        return ((0.5 + 0.5 * _LOG_2PI + dist[1]) * mask.to(dist[1].device)).sum().expand(n)

    def kl(self, old: Dist, new: Dist, mask: torch.Tensor) -> torch.Tensor:
        """KL(old ‖ new) per sample over the task's real action dimensions."""
        if self.discrete:
            lp_old, lp_new = torch.log_softmax(old[0], 1), torch.log_softmax(new[0], 1)
            return (lp_old.exp() * (lp_old - lp_new)).sum(dim=1)
        (m0, s0), (m1, s1) = old, new
        var0, var1 = (2 * s0).exp(), (2 * s1).exp()
        kl = s1 - s0 + (var0 + (m0 - m1).pow(2)) / (2 * var1) - 0.5
        return (kl * mask.to(kl.device)).sum(dim=1)

    def evaluator(
        self, c: int, mask: torch.Tensor
    ) -> Callable[[torch.Tensor, torch.Tensor, torch.Tensor], tuple[torch.Tensor, ...]]:
        """`(inputs, critic_inputs, actions) → (log_probs, entropy, values)` for PPO."""

        def evaluate(
            x: torch.Tensor, xc: torch.Tensor, a: torch.Tensor
        ) -> tuple[torch.Tensor, ...]:
            dist = self.distribution(x, c, mask)
            return (
                self.log_prob(dist, a, mask),
                self.entropy(dist, mask, len(x)),
                self.critic(xc).reshape(-1),
            )

        return evaluate

    # -- snapshots (selection, distillation) -----------------------------------------------

    def snapshot(self) -> dict[str, Any]:
        """A detached copy of the policy's parameters (later steps do not change it)."""
        return {
            "embedding": state_copy(self.embedding),
            "generators": state_copy(self.generators),
            "critic": state_copy(self.critic),
            "log_std": self.log_std.detach().clone(),
        }

    def load_snapshot(self, state: Mapping[str, Any]) -> None:
        self.embedding.load_state_dict(state["embedding"])
        self.generators.load_state_dict(state["generators"])
        self.critic.load_state_dict(state["critic"])
        with torch.no_grad():
            self.log_std.copy_(state["log_std"])


class PolicyPredictor:
    """SB3's `predict` for anything that holds a `policy`, its `tasks` and an `_rng`
    (the adversarial agents and BC)."""

    policy: Policy
    tasks: TaskSet
    _rng: np.random.Generator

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
        action = self.policy.predict(
            self.tasks, observation, task, deterministic=deterministic, rng=self._rng
        )
        return action, None


def _positive_int(v: Any) -> bool:
    return isinstance(v, numbers.Integral) and not isinstance(v, bool) and v > 0


def state_copy(module: nn.Module) -> dict[str, torch.Tensor]:
    """A detached copy of `module`'s state dict (a snapshot that later steps do not change)."""
    return {k: v.detach().clone() for k, v in module.state_dict().items()}


def _masked_logits_np(logits: np.ndarray, mask: torch.Tensor) -> np.ndarray:
    return np.where(mask.numpy() > 0, logits, np.float32(-1e9)).astype(np.float32)


def _uniforms(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Uniforms in (0, 1) for `_gumbel_argmax`, kept off 0 and 1."""
    return rng.random(shape).clip(1e-12, 1.0 - 1e-7)


def _gumbel_argmax(logits: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Samples of the categorical distributions with these logits (Gumbel-max), from
    uniforms `u` (`_uniforms`) of their shape."""
    return np.argmax(logits - np.log(-np.log(u)), axis=1)


def _logsumexp(x: np.ndarray) -> np.ndarray:
    top = x.max(axis=1, keepdims=True)
    return top + np.log(np.exp(x - top).sum(axis=1, keepdims=True))


def _one_hot(idx: np.ndarray, n: int) -> np.ndarray:
    out = np.zeros((len(idx), n), np.float32)
    out[np.arange(len(idx)), idx] = 1.0
    return out


def _small_actions(generator: nn.Sequential) -> None:
    """Scales G's last layer to small initial actions, as SB3 initializes its action net."""
    with torch.no_grad():
        generator[-1].weight.mul_(0.01)
        generator[-1].bias.zero_()
