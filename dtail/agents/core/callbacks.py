"""What runs beside the training loop: periodic evaluation on held-out curve seeds (for
curves and plots only), the selection of the reported policy, and TensorBoard scalars.

Selection (DESIGN §4.4) is the only place a policy is chosen, and it never reads the
environment's reward or success unless it is the oracle:

- ``"final"``: the policy at the end of the phase (the default);
- ``"demo_loss"``: at every evaluation point, the policy whose deterministic actions are
  closest to the demonstrations of every task it acts in (`AdversarialAgent.
  _acting_tasks`; mean squared error in normalized action units for Box actions,
  disagreement rate for Discrete ones) — a signal an imitation learner has;
- ``"demo_states"``: at every evaluation point, the policy whose evaluation episodes visit
  states closest, step by step, to the demonstrations' (`demo_state_distance`): it reads the
  states the policy reaches, never the reward or the success;
- ``"oracle"``: the policy with the best mean success over the curve evaluations — it reads
  the true success, and every result and table that used it says so.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from dtail.agents.core.base import AdversarialAgent

__all__ = [
    "SELECTIONS",
    "TensorBoardLogger",
    "demo_action_error",
    "demo_state_distance",
    "evaluate_tasks",
    "track_best",
]

SELECTIONS = ("final", "demo_loss", "demo_states", "oracle")


def evaluate_tasks(agent: AdversarialAgent, phase: str) -> None:
    """Evaluates every task the policy acts in (`AdversarialAgent._acting_tasks`) on the
    curve seeds (disjoint from the final evaluation's), appends the records to
    `agent.history` and logs them. With `selection: demo_states` a record also holds the
    episodes' `demo_state_distance` (a task with demonstrations)."""
    from dtail.eval import curve_base_seed, evaluate

    by_states = agent.config.selection == "demo_states"
    for s in (agent.tasks[c] for c in agent._acting_tasks()):
        res = evaluate(
            agent,
            s.ref.name,
            n_episodes=agent.config.eval_episodes,
            seed=curve_base_seed(agent.seed),
            physics=dict(s.ref.physics) if s.ref.physics else None,
            task=s.index,
            keep_observations=by_states,
        )
        record: dict[str, Any] = {
            "env_steps": agent.env_steps,
            "phase": phase,
            "task": s.ref.name,
            "role": "source" if s.index == 0 else "target",
            "success": res.success_rate,
            "return": res.mean_return,
            "iteration": agent.counters.iteration,
        }
        if by_states and s.demos is not None and res.observations:
            distance = demo_state_distance(agent, s.index, res.observations)
            record["demo_state_distance"] = distance
            agent.logger.scalar(f"eval/{s.ref.name}/demo_state_distance", distance, agent.env_steps)
        agent.history.append(record)
        agent.logger.scalar(f"eval/{s.ref.name}/success", res.success_rate, agent.env_steps)
        agent.logger.scalar(f"eval/{s.ref.name}/return", res.mean_return, agent.env_steps)


def demo_action_error(agent: AdversarialAgent, c: int, rows: np.ndarray | None = None) -> float:
    """How far the policy's deterministic actions are from task c's demonstrations, over
    every demonstration state or the given `rows` of them (no sampling, no env): mean
    squared error of the clipped mean action over the real action dimensions (Box), or the
    fraction of states where the most likely action differs from the expert's (Discrete)."""
    buf = agent.tasks[c].buffer
    assert buf is not None
    mask = agent.tasks.masks[c]
    x, a = np.asarray(buf.obs), np.asarray(buf.act)
    if rows is not None:
        x, a = x[rows], a[rows]
    out = agent.policy.deterministic_actions(x, c, mask)
    if agent.tasks.discrete:
        return float(np.mean(np.argmax(out, axis=1) != np.argmax(a, axis=1)))
    err = ((np.clip(out, -1.0, 1.0) - a) ** 2 * mask.numpy()).sum(axis=1)
    return float(np.mean(err))


def demo_state_distance(agent: AdversarialAgent, c: int, episodes: Sequence[np.ndarray]) -> float:
    """How far the states of `episodes` (each: the raw states one episode visited, reset
    state first) are from task c's demonstrations, step by step: at each step t, the mean
    squared difference of the normalized network inputs to the nearest demonstration's
    state at the same t, averaged over the steps and episodes. A trajectory that ended
    stays at its last state, so an episode that ends early (or late) against the
    demonstrations pays for the steps where they differ. Reads states only: no reward, no
    success."""
    slot = agent.tasks[c]
    if slot.demos is None:
        raise ValueError(f"task {slot.ref.name!r} has no demonstrations to compare states with")
    if not episodes:
        raise ValueError("demo_state_distance needs at least one episode")
    demos = [agent.tasks.encode(np.asarray(t.obs), c) for t in slot.demos]
    runs = [agent.tasks.encode(np.asarray(raw), c) for raw in episodes]
    longest = max(len(r) for r in [*demos, *runs])

    def held(x: np.ndarray, n: int) -> np.ndarray:  # x's first n steps, its last state held
        return x[np.minimum(np.arange(n), len(x) - 1)]

    # held demonstrations, once: a prefix of them is what each episode is compared with
    theirs_all = np.stack([held(d, longest) for d in demos])  # (K, longest, d)
    demo_len = max(len(d) for d in demos)
    total, count = 0.0, 0
    for x in runs:
        horizon = max(len(x), demo_len)
        per_demo = ((theirs_all[:, :horizon] - held(x, horizon)[None]) ** 2).mean(axis=2)
        total += float(per_demo.min(axis=0).sum())
        count += horizon
    return total / count


def track_best(agent: AdversarialAgent, phase: str) -> None:
    """Keeps a snapshot of the best policy of the phase by the configured selection."""
    mode = agent.config.selection
    if mode == "final":
        return
    latest = [h for h in agent.history if h["iteration"] == agent.counters.iteration]
    if mode == "oracle":
        if not latest:
            return
        score = float(np.mean([h["success"] for h in latest]))
    elif mode == "demo_states":
        latest = [h for h in latest if "demo_state_distance" in h]
        if not latest:
            return
        score = -float(np.mean([h["demo_state_distance"] for h in latest]))
        agent.logger.scalar(f"{phase}/selection/demo_states", -score, agent.env_steps)
    else:
        score = -float(np.mean([demo_action_error(agent, c) for c in agent._acting_tasks()]))
        agent.logger.scalar(f"{phase}/selection/demo_loss", -score, agent.env_steps)
    best = agent.best
    if best is None or best.get("phase") != phase or score >= best["score"]:
        agent.best = {
            "phase": phase,
            "score": score,
            "selection": mode,
            "iteration": agent.counters.iteration,
            "policy": agent.policy.snapshot(),
            "restored": False,
        }


class TensorBoardLogger:
    """TensorBoard scalars under `folder` (None: nothing is written); the writer is opened
    on first use."""

    def __init__(self, folder: str | None) -> None:
        self.folder = folder
        self._writer: Any = None

    def scalar(self, tag: str, value: float, step: int) -> None:
        if self.folder is None:
            return
        if self._writer is None:
            from torch.utils.tensorboard import SummaryWriter

            self._writer = SummaryWriter(self.folder)
        self._writer.add_scalar(tag, value, step)

    def scalars(self, prefix: str, stats: dict[str, float], step: int) -> None:
        if self.folder is None:
            return
        for k, v in stats.items():
            self.scalar(f"{prefix}/{k}", float(v), step)
        self._writer.flush()

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None
