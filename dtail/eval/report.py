"""The adaptation report (DESIGN §4.1): what an adaptation run did to both tasks.

`AdaptationReport` holds the source task's evaluation before and after adaptation, the
target task's after (and optionally before) adaptation, and the cost of adaptation (wall
time, env steps). `method_summary` turns one into the per-method entry of a ``result.json``
(docs/evaluation.md), `source_summary` does the same for a source-only row (plain PPO).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from dtail.eval.evaluate import EvalResult

__all__ = ["AdaptationReport", "method_summary", "source_summary"]


def _check_nonnegative(value: float | int | None, what: str) -> None:
    if value is None:
        return
    if isinstance(value, bool) or not isinstance(value, int | float) or not value >= 0:
        raise ValueError(f"AdaptationReport.{what} must be a number >= 0, got {value!r}")


@dataclass(frozen=True, kw_only=True)
class AdaptationReport:
    """Source and target performance around one adaptation run.

    Attributes:
        source_task: the source task (a dtail env name or a label).
        target_task: the target task.
        method: e.g. ``"DTAIL-GAN"``, ``"DTAIL-GAN + fine-tuning"``, ``"PPO + fine-tuning"``.
        source_before: source-task evaluation before adaptation.
        source_after: source-task evaluation after adaptation.
        target_after: target-task evaluation after adaptation.
        target_before: target-task evaluation before adaptation (zero-shot), if measured.
        wall_time_s: total wall-clock seconds of the adaptation phase.
        env_steps: env steps taken during adaptation (both tasks together).
        source_env_steps: env steps of source training, if known.
        source_wall_time_s: wall-clock seconds of source training, if known.
    """

    source_task: str
    target_task: str
    method: str
    source_before: EvalResult
    source_after: EvalResult
    target_after: EvalResult
    target_before: EvalResult | None = None
    wall_time_s: float
    env_steps: int
    source_env_steps: int | None = None
    source_wall_time_s: float | None = None

    def __post_init__(self) -> None:
        for name in ("source_before", "source_after", "target_after", "target_before"):
            value = getattr(self, name)
            if value is None and name == "target_before":
                continue
            if not isinstance(value, EvalResult):
                raise TypeError(
                    f"AdaptationReport.{name} must be an EvalResult, got {type(value).__name__}"
                )
        if self.source_before.env_name != self.source_after.env_name:
            raise ValueError(
                "AdaptationReport: source_before and source_after evaluate different envs "
                f"({self.source_before.env_name!r} vs {self.source_after.env_name!r})"
            )
        if (
            self.target_before is not None
            and self.target_before.env_name != self.target_after.env_name
        ):
            raise ValueError(
                "AdaptationReport: target_before and target_after evaluate different envs "
                f"({self.target_before.env_name!r} vs {self.target_after.env_name!r})"
            )
        _check_nonnegative(self.wall_time_s, "wall_time_s")
        _check_nonnegative(self.env_steps, "env_steps")
        _check_nonnegative(self.source_env_steps, "source_env_steps")
        _check_nonnegative(self.source_wall_time_s, "source_wall_time_s")

    @property
    def deterioration_pp(self) -> float:
        """Source success before minus after adaptation, in percentage points."""
        return self.source_before.success_pct - self.source_after.success_pct

    @property
    def seconds_per_10k_steps(self) -> float:
        """Adaptation wall time per 10,000 env steps (NaN when no step was taken)."""
        if self.env_steps == 0:
            return math.nan
        return self.wall_time_s / self.env_steps * 10_000

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able dict (with the derived properties); inverse of `from_dict`."""
        return {
            "source_task": self.source_task,
            "target_task": self.target_task,
            "method": self.method,
            "source_before": self.source_before.to_dict(),
            "source_after": self.source_after.to_dict(),
            "target_after": self.target_after.to_dict(),
            "target_before": None if self.target_before is None else self.target_before.to_dict(),
            "wall_time_s": self.wall_time_s,
            "env_steps": self.env_steps,
            "source_env_steps": self.source_env_steps,
            "source_wall_time_s": self.source_wall_time_s,
            "deterioration_pp": self.deterioration_pp,
            "seconds_per_10k_steps": _finite_or_none(self.seconds_per_10k_steps),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> AdaptationReport:
        """Rebuild a report from `to_dict` output (derived keys are recomputed, not read).

        Raises:
            ValueError: a required key is missing.
        """
        required = (
            "source_task",
            "target_task",
            "method",
            "source_before",
            "source_after",
            "target_after",
            "wall_time_s",
            "env_steps",
        )
        missing = [k for k in required if k not in data]
        if missing:
            raise ValueError(f"AdaptationReport dict is missing {missing}; got keys {sorted(data)}")
        target_before = data.get("target_before")
        return cls(
            source_task=str(data["source_task"]),
            target_task=str(data["target_task"]),
            method=str(data["method"]),
            source_before=EvalResult.from_dict(data["source_before"]),
            source_after=EvalResult.from_dict(data["source_after"]),
            target_after=EvalResult.from_dict(data["target_after"]),
            target_before=None if target_before is None else EvalResult.from_dict(target_before),
            wall_time_s=float(data["wall_time_s"]),
            env_steps=int(data["env_steps"]),
            source_env_steps=_opt(int, data.get("source_env_steps")),
            source_wall_time_s=_opt(float, data.get("source_wall_time_s")),
        )

    def __str__(self) -> str:
        lines = [
            f"{self.method}: {self.source_task} → {self.target_task}",
            f"  source before: {self.source_before}",
            f"  source after:  {self.source_after}",
        ]
        if self.target_before is not None:
            lines.append(f"  target before: {self.target_before}")
        lines += [
            f"  target after:  {self.target_after}",
            f"  deterioration: {self.deterioration_pp:+.1f} pp",
            f"  adaptation:    {self.env_steps} env steps in {self.wall_time_s:.1f} s "
            f"({self.seconds_per_10k_steps:.1f} s per 10k steps)",
        ]
        return "\n".join(lines)


def _opt(cast: Any, value: Any) -> Any:
    return None if value is None else cast(value)


def _finite_or_none(value: float) -> float | None:
    return value if math.isfinite(value) else None


def method_summary(report: AdaptationReport) -> dict[str, Any]:
    """One method entry of a ``result.json`` (``result["methods"][report.method]``).

    Keys: ``source_before``, ``source_after``, ``target_after`` (`EvalResult.to_dict`),
    ``target_before`` (only when measured), ``deterioration_pp``, ``seconds_per_10k_steps``
    (``None`` when no env step was taken), ``wall_time_s``, ``env_steps``, and
    ``source_env_steps`` / ``source_wall_time_s`` when known, plus ``source_task`` /
    ``target_task``. `dtail.eval.aggregate` reads exactly this shape.
    """
    entry: dict[str, Any] = {
        "source_task": report.source_task,
        "target_task": report.target_task,
        "source_before": report.source_before.to_dict(),
        "source_after": report.source_after.to_dict(),
        "target_after": report.target_after.to_dict(),
    }
    if report.target_before is not None:
        entry["target_before"] = report.target_before.to_dict()
    entry["deterioration_pp"] = report.deterioration_pp
    entry["seconds_per_10k_steps"] = _finite_or_none(report.seconds_per_10k_steps)
    entry["wall_time_s"] = report.wall_time_s
    entry["env_steps"] = report.env_steps
    if report.source_env_steps is not None:
        entry["source_env_steps"] = report.source_env_steps
    if report.source_wall_time_s is not None:
        entry["source_wall_time_s"] = report.source_wall_time_s
    return entry


def source_summary(
    result: EvalResult,
    *,
    wall_time_s: float | None = None,
    env_steps: int | None = None,
) -> dict[str, Any]:
    """The entry of a source-only method (the ``"PPO"`` row): ``{"source": result, ...}``.

    Args:
        result: the source-task evaluation of the trained policy.
        wall_time_s: training wall time, if known.
        env_steps: training env steps, if known.
    """
    entry: dict[str, Any] = {"source": result.to_dict()}
    if wall_time_s is not None:
        entry["wall_time_s"] = float(wall_time_s)
    if env_steps is not None:
        entry["env_steps"] = int(env_steps)
    return entry
