"""The "no collapse" criterion of issue 4: once a task reaches ``reach`` success, every later
evaluation of it stays at or above ``floor``."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from dtail.eval.plots import validate_history

__all__ = ["collapse_check"]


def collapse_check(
    history: Sequence[Mapping[str, Any]],
    *,
    reach: float = 0.95,
    floor: float = 0.90,
) -> dict[str, dict[str, Any]]:
    """Per task: when success first reached ``reach``, and whether it ever fell below ``floor``.

    Points are ordered by ``env_steps`` per task (ties keep their history order).

    Args:
        history: evaluation points (`dtail.eval.plots.validate_history`).
        reach: the success (0..1) a task must reach.
        floor: the success (0..1) every later evaluation must keep (``floor <= reach``).

    Returns:
        ``{task: {"role", "n_evaluations", "reached": bool, "reached_at": env_steps | None,
        "stable": bool, "violations": [points below floor after reaching], "max_success",
        "final_success"}}``. ``stable`` is True when no later point fell below ``floor``
        (vacuously True for a task that never reached ``reach`` — check ``reached``).

    Raises:
        ValueError: bad ``reach`` / ``floor`` or a malformed history.
    """
    if not 0.0 <= floor <= reach <= 1.0:
        raise ValueError(f"need 0 <= floor <= reach <= 1, got reach={reach}, floor={floor}")
    points = validate_history(history)
    by_task: dict[str, list[Mapping[str, Any]]] = {}
    for point in points:
        by_task.setdefault(str(point["task"]), []).append(point)
    report: dict[str, dict[str, Any]] = {}
    for task, mine in by_task.items():
        mine = sorted(mine, key=lambda p: int(p["env_steps"]))
        reached_index = next((i for i, p in enumerate(mine) if float(p["success"]) >= reach), None)
        violations = []
        if reached_index is not None:
            violations = [
                {
                    "env_steps": int(p["env_steps"]),
                    "phase": p["phase"],
                    "success": float(p["success"]),
                }
                for p in mine[reached_index + 1 :]
                if float(p["success"]) < floor
            ]
        report[task] = {
            "role": mine[0]["role"],
            "n_evaluations": len(mine),
            "reached": reached_index is not None,
            "reached_at": None if reached_index is None else int(mine[reached_index]["env_steps"]),
            "stable": not violations,
            "violations": violations,
            "max_success": max(float(p["success"]) for p in mine),
            "final_success": float(mine[-1]["success"]),
        }
    return report
