"""What runs beside the training loop: periodic evaluation on held-out curve seeds (for
curves and plots only), the selection of the reported policy, and TensorBoard scalars.

Selection (DESIGN §4.4) is the only place a policy is chosen, and it never reads the
environment's reward or success unless it is the oracle:

- ``"final"``: the policy at the end of the phase (the default);
- ``"demo_loss"``: at every evaluation point, the policy whose deterministic actions are
  closest to the demonstrations of every task it acts in (`AdversarialAgent.
  _acting_tasks`; mean squared error in normalized action units for Box actions,
  disagreement rate for Discrete ones) — a signal an imitation learner has;
- ``"oracle"``: the policy with the best mean success over the curve evaluations — it reads
  the true success, and every result and table that used it says so.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from dtail.agents.core.base import AdversarialAgent

__all__ = ["SELECTIONS", "TensorBoardLogger", "demo_action_error", "evaluate_tasks", "track_best"]

SELECTIONS = ("final", "demo_loss", "oracle")


def evaluate_tasks(agent: AdversarialAgent, phase: str) -> None:
    """Evaluates every task the policy acts in (`AdversarialAgent._acting_tasks`) on the
    curve seeds (disjoint from the final evaluation's), appends the records to
    `agent.history` and logs them."""
    from dtail.eval import curve_base_seed, evaluate

    for s in (agent.tasks[c] for c in agent._acting_tasks()):
        res = evaluate(
            agent,
            s.ref.name,
            n_episodes=agent.config.eval_episodes,
            seed=curve_base_seed(agent.seed),
            physics=dict(s.ref.physics) if s.ref.physics else None,
            task=s.index,
        )
        agent.history.append(
            {
                "env_steps": agent.env_steps,
                "phase": phase,
                "task": s.ref.name,
                "role": "source" if s.index == 0 else "target",
                "success": res.success_rate,
                "return": res.mean_return,
                "iteration": agent.counters.iteration,
            }
        )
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


def track_best(agent: AdversarialAgent, phase: str) -> None:
    """Keeps a snapshot of the best policy of the phase by the configured selection."""
    mode = agent.config.selection
    if mode == "final":
        return
    if mode == "oracle":
        latest = [h for h in agent.history if h["iteration"] == agent.counters.iteration]
        if not latest:
            return
        score = float(np.mean([h["success"] for h in latest]))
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
