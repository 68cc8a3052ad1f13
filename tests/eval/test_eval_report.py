"""AdaptationReport arithmetic, dict round trip, method entries."""

from __future__ import annotations

import json
import math

import pytest

from dtail.eval import AdaptationReport, EvalResult, method_summary, source_summary


def fake_eval(env: str, successes: list[bool], returns: list[float] | None = None) -> EvalResult:
    n = len(successes)
    rets = returns or [float(i) for i in range(n)]
    return EvalResult(
        env_name=env,
        n_episodes=n,
        success_rate=sum(successes) / n,
        mean_return=sum(rets) / n,
        std_return=0.0,
        returns=tuple(rets),
        successes=tuple(successes),
        lengths=(10,) * n,
        seeds=tuple(range(1_000_000, 1_000_000 + n)),
        wall_time_s=0.1,
        seed=0,
    )


def report(**overrides: object) -> AdaptationReport:
    fields: dict[str, object] = {
        "source_task": "pendulum",
        "target_task": "cartpole-continuous",
        "method": "DTAIL-GAN",
        "source_before": fake_eval("pendulum", [True] * 20),
        "source_after": fake_eval("pendulum", [True] * 17 + [False] * 3),
        "target_after": fake_eval("cartpole-continuous", [True] * 19 + [False]),
        "wall_time_s": 50.0,
        "env_steps": 200_000,
        "source_env_steps": 100_000,
        "source_wall_time_s": 30.0,
    }
    fields.update(overrides)
    return AdaptationReport(**fields)  # type: ignore[arg-type]


def test_deterioration_and_time_per_10k_steps() -> None:
    r = report()
    assert r.deterioration_pp == pytest.approx(15.0)  # 100 % → 85 %
    assert r.seconds_per_10k_steps == pytest.approx(2.5)
    better = report(source_after=fake_eval("pendulum", [True] * 20))
    assert better.deterioration_pp == 0.0
    assert math.isnan(report(env_steps=0).seconds_per_10k_steps)
    text = str(r)
    assert "DTAIL-GAN: pendulum → cartpole-continuous" in text and "+15.0 pp" in text


def test_dict_round_trip_through_json() -> None:
    r = report(target_before=fake_eval("cartpole-continuous", [False] * 20))
    data = json.loads(json.dumps(r.to_dict(), allow_nan=False))
    assert data["deterioration_pp"] == pytest.approx(15.0)
    assert AdaptationReport.from_dict(data) == r
    assert AdaptationReport.from_dict(report().to_dict()) == report()


def test_bad_reports() -> None:
    with pytest.raises(ValueError, match="different envs"):
        report(source_after=fake_eval("cartpole", [True]))
    with pytest.raises(ValueError, match="env_steps"):
        report(env_steps=-1)
    with pytest.raises(TypeError, match="target_after"):
        report(target_after={"success_rate": 1.0})
    with pytest.raises(ValueError, match="missing"):
        AdaptationReport.from_dict({"method": "DTAIL-GAN"})


def test_method_summary_shape() -> None:
    entry = method_summary(report())
    assert entry["source_before"]["success_rate"] == 1.0
    assert entry["source_after"]["success_rate"] == pytest.approx(0.85)
    assert entry["target_after"]["success_rate"] == pytest.approx(0.95)
    assert entry["deterioration_pp"] == pytest.approx(15.0)
    assert entry["seconds_per_10k_steps"] == pytest.approx(2.5)
    assert entry["wall_time_s"] == 50.0 and entry["env_steps"] == 200_000
    assert "target_before" not in entry
    assert method_summary(report(env_steps=0))["seconds_per_10k_steps"] is None
    json.dumps(entry, allow_nan=False)
    ppo = source_summary(fake_eval("pendulum", [True, False]), wall_time_s=3.0, env_steps=10)
    assert ppo["source"]["success_rate"] == 0.5 and ppo["env_steps"] == 10
