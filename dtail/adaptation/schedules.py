"""Repetition schedules (in Rust): at each adaptation iteration, review the source task
(`step()` returns True) or learn the target task (False).

Each schedule's `state_dict()` / `load_state_dict()` restore its exact future sequence, so
a checkpointed run resumes bit-exactly.
"""

from __future__ import annotations

import math
from typing import Any, Protocol, runtime_checkable

from dtail import _rust
from dtail._arrays import check_seed

__all__ = ["Bernoulli", "ForgettingCurve", "Never", "Schedule", "make_schedule"]


@runtime_checkable
class Schedule(Protocol):
    """What the adaptation loop needs of a schedule."""

    def step(self) -> bool:
        """True: review the source task at this iteration."""
        ...

    def state_dict(self) -> dict[str, Any]:
        """Plain-Python state that restores the exact sequence."""
        ...

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restores `state_dict()`'s output."""
        ...


def _check_kind(state: dict[str, Any], kind: str) -> None:
    if state.get("kind") != kind:
        raise ValueError(f"state is of a {state.get('kind')!r} schedule, not {kind!r}")


class Bernoulli:
    """Review the source task with probability `lam` at every iteration (thesis: λ = 0.1)."""

    def __init__(self, lam: float = 0.1, *, seed: int) -> None:
        if not isinstance(lam, int | float) or isinstance(lam, bool) or not 0.0 <= lam <= 1.0:
            raise ValueError(f"lam must lie in [0, 1], got {lam!r}")
        self._core = _rust.BernoulliSchedule(float(lam), check_seed(seed))

    @property
    def lam(self) -> float:
        """Review probability."""
        return self._core.lam

    @property
    def steps(self) -> int:
        """Iterations decided so far."""
        return self._core.steps

    @property
    def reviews(self) -> int:
        """Reviews decided so far."""
        return self._core.reviews

    def step(self) -> bool:
        """True with probability `lam`."""
        return self._core.step()

    def state_dict(self) -> dict[str, Any]:
        return {
            "kind": "bernoulli",
            "lam": self._core.lam,
            "rng_state": list(self._core.rng_state),
            "steps": self._core.steps,
            "reviews": self._core.reviews,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        _check_kind(state, "bernoulli")
        self._core.restore(
            float(state["lam"]),
            [int(s) for s in state["rng_state"]],
            int(state["steps"]),
            int(state["reviews"]),
        )

    def __repr__(self) -> str:
        return f"Bernoulli(lam={self.lam}, steps={self.steps}, reviews={self.reviews})"


class ForgettingCurve:
    """Spaced repetition on Ebbinghaus' forgetting curve.

    Retention R = exp(−t / S), with t the iterations since the last review and S the memory
    strength (starting at `initial_strength`). A review happens when R < `threshold`; each
    review multiplies S by `growth`, so the k-th interval is ⌊S₀·growthᵏ·ln(1/threshold)⌋ + 1
    iterations: intervals grow geometrically.
    """

    def __init__(
        self, initial_strength: float = 5.0, growth: float = 1.5, threshold: float = 0.5
    ) -> None:
        self._core = _rust.ForgettingCurveSchedule(
            float(initial_strength), float(growth), float(threshold)
        )

    @property
    def retention(self) -> float:
        """Current retention exp(−t / S)."""
        return self._core.retention

    @property
    def strength(self) -> float:
        """Current memory strength S."""
        return self._core.strength

    @property
    def steps(self) -> int:
        return self._core.steps

    @property
    def reviews(self) -> int:
        return self._core.reviews

    def step(self) -> bool:
        """True when retention has fallen below the threshold (then S grows)."""
        return self._core.step()

    def next_interval(self) -> int:
        """Iterations from the last review to the next one at the current strength."""
        return math.floor(self._core.strength * math.log(1.0 / self._core.threshold)) + 1

    def state_dict(self) -> dict[str, Any]:
        c = self._core
        return {
            "kind": "forgetting_curve",
            "initial_strength": c.initial_strength,
            "growth": c.growth,
            "threshold": c.threshold,
            "strength": c.strength,
            "since_review": c.since_review,
            "steps": c.steps,
            "reviews": c.reviews,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        _check_kind(state, "forgetting_curve")
        self._core.restore(
            float(state["initial_strength"]),
            float(state["growth"]),
            float(state["threshold"]),
            float(state["strength"]),
            int(state["since_review"]),
            int(state["steps"]),
            int(state["reviews"]),
        )

    def __repr__(self) -> str:
        c = self._core
        return (
            f"ForgettingCurve(S={c.strength:g}, growth={c.growth}, "
            f"threshold={c.threshold}, reviews={c.reviews})"
        )


class Never:
    """Never review: plain fine-tuning on the target task (the DTAIL-GAN + fine-tuning baseline)."""

    def __init__(self) -> None:
        self.steps = 0

    @property
    def reviews(self) -> int:
        """Always 0."""
        return 0

    def step(self) -> bool:
        self.steps += 1
        return False

    def state_dict(self) -> dict[str, Any]:
        return {"kind": "never", "steps": self.steps, "reviews": 0}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        _check_kind(state, "never")
        self.steps = int(state["steps"])

    def __repr__(self) -> str:
        return f"Never(steps={self.steps})"


def make_schedule(name: str, *, seed: int = 0, **params: Any) -> Schedule:
    """A schedule by name: `bernoulli` (lam), `forgetting_curve` (initial_strength, growth,
    threshold) or `never`."""
    if name == "bernoulli":
        return Bernoulli(params.pop("lam", 0.1), seed=seed, **params)
    if name == "forgetting_curve":
        return ForgettingCurve(**params)
    if name == "never":
        if params:
            raise ValueError(f"the never schedule takes no parameters, got {sorted(params)}")
        return Never()
    raise ValueError(f"unknown schedule {name!r}; choose bernoulli, forgetting_curve or never")
