"""Review selection for continual adaptation over many tasks (issue 15 §1).

While an agent learns task k (k = 1, 2, …), a *review selector* decides at every iteration
whether to learn task k or to review one of the earlier tasks 0..k−1, and which one:

- `UniformReview(when)`: a two-task schedule (`dtail.adaptation.schedules.Schedule`,
  ``step() → bool``) decides *when* to review; the reviewed task is drawn uniformly over the
  earlier tasks (seeded). `Bernoulli(lam, seed)` is the usual `when` (review with
  probability λ); `make_selector("bernoulli", ...)` builds that pair.
- `LowestRetention`: the forgetting-curve idea of the thesis's chapter 7 applied per task —
  review the earlier task whose *estimated* retention is lowest, when it has fallen below a
  threshold. Retention is estimated without the environment's reward or success (no env
  step at all): from the policy's action error on the task's demonstration states
  (`dtail.agents.core.callbacks.demo_action_error`, computed by the agent on a fixed probe
  subset of each task's demonstration pairs),

      R_j = (e_j* + ε) / (e_j + ε)  ∈ (0, 1],

  e_j the current mean squared action error on task j's probe pairs (normalized action
  units, summed over the task's action dimensions), e_j* the lowest error seen for task j
  by this selector — in its own phase, or (``carry_over``) since task j became an earlier
  task, carried from phase to phase —, ε
  a floor that keeps tiny errors from reading as large relative changes. R_j = 1: the
  policy acts on j's demonstration states as well as it ever did; R_j = 0.5: its error has
  doubled. A review happens when min_j R_j < `threshold` and at least `min_interval`
  iterations passed since the previous review.

Selectors count the reviews they spend per task (`reviews_per_task`) and restore their
exact future decisions from `state_dict()` (checkpoints resume bit-exactly).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np

from dtail._arrays import check_seed
from dtail.adaptation.schedules import Bernoulli, ForgettingCurve, Never, Schedule

__all__ = [
    "RETENTION_PROBE_PAIRS",
    "SELECTORS",
    "LowestRetention",
    "ReviewSelector",
    "UniformReview",
    "adapt_phase",
    "make_selector",
    "probe_errors",
    "retention_from_errors",
]

RETENTION_PROBE_PAIRS = 2048
"""Demonstration pairs per earlier task on which a `LowestRetention` selector's action error
is measured (a fixed, seeded subset; all pairs when a task has fewer)."""


def adapt_phase(k: int) -> str:
    """The phase name of the adaptation to task k: "adapt" for the first target (k = 1,
    the two-task protocol), "adapt<k>" for later ones."""
    if isinstance(k, bool) or not isinstance(k, int) or k < 1:
        raise ValueError(f"k must be an int >= 1 (task 0 is trained by train()), got {k!r}")
    return "adapt" if k == 1 else f"adapt{k}"


def probe_errors(agent: Any, n: int) -> np.ndarray:
    """The policy's action error (`dtail.agents.core.callbacks.demo_action_error`) on each
    of the agent's first `n` tasks, on a fixed seeded subset of at most
    `RETENTION_PROBE_PAIRS` demonstration pairs per task. No env step, no reward: what a
    `LowestRetention` selector estimates retention from."""
    from dtail.agents.core.callbacks import demo_action_error

    out = np.zeros(n)
    for j in range(n):
        buf = agent.tasks[j].buffer
        assert buf is not None
        size = len(buf)
        rows = None
        if size > RETENTION_PROBE_PAIRS:
            rng = np.random.default_rng((agent.seed * 1_000_003 + j) % 2**32)
            rows = np.sort(rng.choice(size, RETENTION_PROBE_PAIRS, replace=False))
        out[j] = demo_action_error(agent, j, rows)
    return out


SELECTORS = ("bernoulli", "retention", "forgetting_curve", "never")
"""Selector names of `make_selector`."""


@runtime_checkable
class ReviewSelector(Protocol):
    """What the continual adaptation loop needs of a review selector."""

    def choose(self, n_earlier: int, errors: Callable[[], np.ndarray]) -> int | None:
        """The earlier task to review at this iteration (0..n_earlier−1), or None: learn
        the new task. `errors()` returns the policy's demonstration action error of each
        earlier task (called only by selectors that need it)."""
        ...

    @property
    def reviews_per_task(self) -> list[int]:
        """Reviews spent on each earlier task so far."""
        ...

    def state_dict(self) -> dict[str, Any]:
        """Plain-Python state that restores the exact sequence."""
        ...

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restores `state_dict()`'s output."""
        ...


def _count(reviews: list[int], j: int) -> None:
    while len(reviews) <= j:
        reviews.append(0)
    reviews[j] += 1


class UniformReview:
    """A two-task schedule decides when to review; the task is uniform over earlier ones.

    With one earlier task no draw is made, so the decisions are exactly those of `when`
    (the two-task behaviour).

    Args:
        when: a `Schedule` (`Bernoulli`, `ForgettingCurve`, `Never`).
        seed: seeds the choice of the reviewed task.
    """

    def __init__(self, when: Schedule, *, seed: int) -> None:
        if not isinstance(when, Schedule):
            raise TypeError(f"when must be a dtail schedule, got {type(when).__name__}")
        self.when = when
        self.seed = check_seed(seed)
        self._rng = np.random.default_rng(self.seed)
        self._reviews: list[int] = []

    @property
    def reviews_per_task(self) -> list[int]:
        return list(self._reviews)

    def choose(self, n_earlier: int, errors: Callable[[], np.ndarray]) -> int | None:
        _check_n(n_earlier)
        if not self.when.step():
            return None
        j = 0 if n_earlier == 1 else int(self._rng.integers(0, n_earlier))
        _count(self._reviews, j)
        return j

    def state_dict(self) -> dict[str, Any]:
        return {
            "kind": "uniform_review",
            "when": self.when.state_dict(),
            "seed": self.seed,
            "rng": self._rng.bit_generator.state,
            "reviews": list(self._reviews),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if state.get("kind") != "uniform_review":
            raise ValueError(f"state is of a {state.get('kind')!r} selector, not 'uniform_review'")
        self.when.load_state_dict(dict(state["when"]))
        self._rng.bit_generator.state = state["rng"]
        self._reviews = [int(r) for r in state["reviews"]]

    def __repr__(self) -> str:
        return f"UniformReview({self.when!r}, reviews={self._reviews})"


def retention_from_errors(
    errors: Sequence[float] | np.ndarray, best: Sequence[float] | np.ndarray, *, epsilon: float
) -> np.ndarray:
    """Estimated retention R_j = (best_j + ε) / (error_j + ε), clipped to [0, 1] (see the
    module docstring)."""
    e = np.asarray(errors, np.float64)
    b = np.asarray(best, np.float64)
    if e.shape != b.shape:
        raise ValueError(f"errors {e.shape} and best {b.shape} differ in shape")
    return np.clip((b + epsilon) / (e + epsilon), 0.0, 1.0)


class LowestRetention:
    """Review the earlier task with the lowest estimated retention, when it is below
    `threshold` (the module docstring defines the estimate; no reward, no env step).

    Args:
        threshold: review when min_j R_j < threshold (in (0, 1]; 0.5: an error doubled).
        epsilon: the error floor ε of R_j (normalized action units², > 0).
        min_interval: iterations from one review to the next at the least (≥ 1).
        carry_over: take the best errors e_j* of the previous phase's selector (`inherit`,
            called by `ContinualAgent.adapt`, e.g. `DTAILGAN.adapt`, when a new task's phase
            begins), so drift is measured from the lowest error since task j was learned;
            False: from the lowest error of this selector's own phase (its error when the
            phase began, at the most).
    """

    def __init__(
        self,
        threshold: float = 0.5,
        *,
        epsilon: float = 0.01,
        min_interval: int = 1,
        carry_over: bool = False,
    ) -> None:
        if isinstance(threshold, bool) or not isinstance(threshold, int | float):
            raise ValueError(f"threshold must be a number in (0, 1], got {threshold!r}")
        if not 0.0 < threshold <= 1.0:
            raise ValueError(f"threshold must lie in (0, 1], got {threshold!r}")
        if isinstance(epsilon, bool) or not isinstance(epsilon, int | float) or not epsilon > 0:
            raise ValueError(f"epsilon must be > 0, got {epsilon!r}")
        if isinstance(min_interval, bool) or not isinstance(min_interval, int) or min_interval < 1:
            raise ValueError(f"min_interval must be an int >= 1, got {min_interval!r}")
        if not isinstance(carry_over, bool):
            raise ValueError(f"carry_over must be True or False, got {carry_over!r}")
        self.threshold = float(threshold)
        self.epsilon = float(epsilon)
        self.min_interval = int(min_interval)
        self.carry_over = carry_over
        self.best: list[float] = []
        """Lowest error seen per earlier task."""
        self.last_retention: list[float] = []
        """R_j at the latest decision."""
        self.steps = 0
        self._since_review = min_interval  # the first iteration may review
        self._reviews: list[int] = []

    @property
    def reviews_per_task(self) -> list[int]:
        return list(self._reviews)

    def inherit(self, previous: dict[str, Any]) -> None:
        """With `carry_over`, starts from the best errors of `previous` (the state of the
        previous phase's `LowestRetention`); otherwise, or for another kind, nothing."""
        if self.carry_over and previous.get("kind") == "lowest_retention" and not self.steps:
            self.best = [float(b) for b in previous["best"]]

    def retention(self, errors: Sequence[float] | np.ndarray) -> np.ndarray:
        """Updates the best errors with `errors` (one per earlier task; a task seen for the
        first time starts at its current error) and returns R_j."""
        e = np.asarray(errors, np.float64).reshape(-1)
        if not np.all(np.isfinite(e)) or np.any(e < 0):
            raise ValueError(f"errors must be finite and >= 0, got {e}")
        for j, v in enumerate(e):
            if j < len(self.best):
                self.best[j] = min(self.best[j], float(v))
            else:
                self.best.append(float(v))
        r = retention_from_errors(e, self.best[: len(e)], epsilon=self.epsilon)
        self.last_retention = [float(x) for x in r]
        return r

    def choose(self, n_earlier: int, errors: Callable[[], np.ndarray]) -> int | None:
        _check_n(n_earlier)
        self.steps += 1
        e = np.asarray(errors(), np.float64).reshape(-1)
        if len(e) != n_earlier:
            raise ValueError(f"errors() gave {len(e)} values for {n_earlier} earlier tasks")
        r = self.retention(e)
        self._since_review += 1
        j = int(np.argmin(r))
        if r[j] >= self.threshold or self._since_review <= self.min_interval - 1:
            return None
        self._since_review = 0
        _count(self._reviews, j)
        return j

    def state_dict(self) -> dict[str, Any]:
        return {
            "kind": "lowest_retention",
            "threshold": self.threshold,
            "epsilon": self.epsilon,
            "min_interval": self.min_interval,
            "carry_over": self.carry_over,
            "best": list(self.best),
            "last_retention": list(self.last_retention),
            "steps": self.steps,
            "since_review": self._since_review,
            "reviews": list(self._reviews),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if state.get("kind") != "lowest_retention":
            raise ValueError(
                f"state is of a {state.get('kind')!r} selector, not 'lowest_retention'"
            )
        self.threshold = float(state["threshold"])
        self.epsilon = float(state["epsilon"])
        self.min_interval = int(state["min_interval"])
        self.carry_over = bool(state.get("carry_over", False))
        self.best = [float(b) for b in state["best"]]
        self.last_retention = [float(b) for b in state["last_retention"]]
        self.steps = int(state["steps"])
        self._since_review = int(state["since_review"])
        self._reviews = [int(r) for r in state["reviews"]]

    def __repr__(self) -> str:
        return (
            f"LowestRetention(threshold={self.threshold}, epsilon={self.epsilon}, "
            f"min_interval={self.min_interval}, carry_over={self.carry_over}, "
            f"reviews={self._reviews})"
        )


def _check_n(n_earlier: int) -> None:
    if isinstance(n_earlier, bool) or not isinstance(n_earlier, int) or n_earlier < 1:
        raise ValueError(f"n_earlier must be an int >= 1, got {n_earlier!r}")


def make_selector(name: str, *, seed: int = 0, **params: Any) -> ReviewSelector:
    """A review selector by name: ``bernoulli`` (lam; uniform over earlier tasks),
    ``retention`` (`LowestRetention`: threshold, epsilon, min_interval), ``forgetting_curve``
    (the two-task spaced-repetition timer with uniform choice: initial_strength, growth,
    threshold) or ``never`` (sequential fine-tuning)."""
    if name == "bernoulli":
        lam = params.pop("lam", 0.1)
        if params:
            raise ValueError(f"the bernoulli selector takes only lam, got {sorted(params)}")
        return UniformReview(Bernoulli(lam, seed=seed), seed=seed + 1)
    if name == "retention":
        return LowestRetention(**params)
    if name == "forgetting_curve":
        return UniformReview(ForgettingCurve(**params), seed=seed + 1)
    if name == "never":
        if params:
            raise ValueError(f"the never selector takes no parameters, got {sorted(params)}")
        return UniformReview(Never(), seed=seed + 1)
    raise ValueError(f"unknown review selector {name!r}; choose one of {SELECTORS}")
