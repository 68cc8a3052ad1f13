"""dtail.adaptation.schedules: rates, intervals, exact restore, errors."""

from __future__ import annotations

import itertools
import math

import pytest

from dtail.adaptation import Bernoulli, ForgettingCurve, Never, make_schedule


@pytest.mark.parametrize("lam", [0.0, 0.1, 0.5, 1.0])
def test_bernoulli_reviews_at_rate_lam(lam: float) -> None:
    s = Bernoulli(lam, seed=0)
    n = 20_000
    rate = sum(s.step() for _ in range(n)) / n
    assert abs(rate - lam) < 0.012
    assert s.steps == n


def test_bernoulli_seeded_and_restorable() -> None:
    a, b, c = Bernoulli(0.3, seed=1), Bernoulli(0.3, seed=1), Bernoulli(0.3, seed=2)
    seq_a = [a.step() for _ in range(200)]
    assert seq_a == [b.step() for _ in range(200)]
    assert seq_a != [c.step() for _ in range(200)]
    state = a.state_dict()
    future = [a.step() for _ in range(100)]
    d = Bernoulli(0.9, seed=99)
    d.load_state_dict(state)
    assert [d.step() for _ in range(100)] == future
    assert d.lam == 0.3


def test_forgetting_curve_intervals_grow_geometrically() -> None:
    s = ForgettingCurve(initial_strength=4.0, growth=2.0, threshold=0.5)
    reviews = [i for i in range(1, 400) if s.step()]
    intervals = [reviews[0]] + [b - a for a, b in itertools.pairwise(reviews)]
    expect = [math.floor(4.0 * 2.0**k * math.log(2)) + 1 for k in range(len(intervals))]
    assert intervals == expect
    assert s.retention == pytest.approx(math.exp(-(399 - reviews[-1]) / s.strength))


def test_forgetting_curve_restore_and_next_interval() -> None:
    s = ForgettingCurve(3.0, 1.5, 0.4)
    for _ in range(17):
        s.step()
    state = s.state_dict()
    future = [s.step() for _ in range(60)]
    r = ForgettingCurve(1.0, 1.0, 0.9)
    r.load_state_dict(state)
    assert [r.step() for _ in range(60)] == future
    assert ForgettingCurve(2.0, 2.0, 0.5).next_interval() == 2


def test_never_and_factory() -> None:
    n = Never()
    assert not any(n.step() for _ in range(50))
    assert isinstance(make_schedule("bernoulli", lam=0.2, seed=3), Bernoulli)
    assert isinstance(
        make_schedule("forgetting_curve", initial_strength=2.0, growth=1.2, threshold=0.5),
        ForgettingCurve,
    )
    assert isinstance(make_schedule("never"), Never)
    with pytest.raises(ValueError, match="unknown schedule"):
        make_schedule("sometimes")
    with pytest.raises(ValueError, match="is of a 'never' schedule"):
        Bernoulli(0.1, seed=0).load_state_dict(n.state_dict())


@pytest.mark.parametrize("lam", [-0.1, 1.5, float("nan"), True])
def test_bernoulli_rejects_lam_outside_unit_interval(lam: float) -> None:
    with pytest.raises(ValueError, match="lam"):
        Bernoulli(lam, seed=0)


@pytest.mark.parametrize(
    "kw,name",
    [
        ({"initial_strength": 0.0}, "initial_strength"),
        ({"growth": 0.5}, "growth"),
        ({"threshold": 1.0}, "threshold"),
        ({"threshold": 0.0}, "threshold"),
    ],
)
def test_forgetting_curve_rejects_bad_parameters(kw: dict, name: str) -> None:
    args = {"initial_strength": 2.0, "growth": 1.5, "threshold": 0.5, **kw}
    with pytest.raises(ValueError, match=name):
        ForgettingCurve(**args)
