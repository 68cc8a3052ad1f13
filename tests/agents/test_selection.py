"""Selection of the reported policy (DESIGN §4.4): only `selection="oracle"` reads the
environment's success; "final" and "demo_loss" never do."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from controllers import collect

import dtail.eval as dtail_eval
from dtail.agents import GAIL, DTAILGANConfig, GAILConfig
from dtail.agents.core import demo_action_error
from dtail.eval import EvalResult

TINY = dict(n_envs=2, n_steps=32, n_epochs=2, batch_size=32, disc_batch_size=64)


@pytest.fixture(scope="module")
def demos():
    return collect("pendulum", 3, 0)


def _fake_evaluate(successes):
    """An `evaluate` whose success rates come from `successes` (one per call)."""
    it = iter(successes)

    def fake(policy, env_name, *, n_episodes, seed, physics=None, task=None, **kw):
        s = next(it)
        return EvalResult.from_dict(
            {
                "env_name": env_name,
                "n_episodes": 1,
                "success_rate": float(s),
                "mean_return": float(s),
                "std_return": 0.0,
                "returns": [float(s)],
                "successes": [bool(s)],
                "lengths": [200],
                "seeds": [0],
                "wall_time_s": 0.0,
            }
        )

    return fake


def _trained(demos, monkeypatch, selection, successes, tensorboard_log=None) -> GAIL:
    monkeypatch.setattr(dtail_eval, "evaluate", _fake_evaluate(successes))
    agent = GAIL(
        "pendulum",
        demos,
        config={**TINY, "selection": selection, "eval_every": 1, "eval_episodes": 1},
        seed=0,
        tensorboard_log=tensorboard_log,
        verbose=0,
    )
    return agent.train(64 * 6)


def _params(agent) -> list[torch.Tensor]:
    return [p.detach().clone() for p in agent.policy.parameters()]


@pytest.mark.parametrize("selection", ["final", "demo_loss"])
def test_honest_selection_ignores_env_success(demos, monkeypatch, selection) -> None:
    a = _trained(demos, monkeypatch, selection, [0, 1, 0, 0, 1, 0])
    b = _trained(demos, monkeypatch, selection, [1, 0, 1, 1, 0, 1])
    for x, y in zip(_params(a), _params(b), strict=True):
        assert torch.equal(x, y)
    assert [h["success"] for h in a.history] != [h["success"] for h in b.history]
    if selection == "demo_loss":
        assert a.best is not None and a.best["selection"] == "demo_loss" and a.best["restored"]


def test_oracle_selection_follows_env_success(demos, monkeypatch) -> None:
    a = _trained(demos, monkeypatch, "oracle", [0, 1, 0, 0, 0, 0])
    b = _trained(demos, monkeypatch, "oracle", [0, 0, 0, 0, 1, 0])
    assert a.best["iteration"] == 2 and b.best["iteration"] == 5
    assert a.best["selection"] == "oracle"
    assert any(not torch.equal(x, y) for x, y in zip(_params(a), _params(b), strict=True))


def test_demo_loss_selection_restores_the_closest_policy(demos, monkeypatch, tmp_path) -> None:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    agent = _trained(demos, monkeypatch, "demo_loss", [0] * 6, tensorboard_log=tmp_path)
    assert agent.best is not None
    assert -agent.best["score"] == pytest.approx(demo_action_error(agent, 0), rel=1e-6)
    agent.logger.close()
    events = EventAccumulator(str(tmp_path))
    events.Reload()
    logged = [e.value for e in events.Scalars("train/selection/demo_loss")]
    assert len(logged) == 6 and min(logged) == pytest.approx(-agent.best["score"], rel=1e-5)


def test_selection_config() -> None:
    with pytest.raises(ValueError, match="selection"):
        GAILConfig(selection="best")
    with pytest.raises(ValueError, match="eval_every"):
        GAILConfig(selection="demo_loss", eval_every=0)
    with pytest.warns(DeprecationWarning, match="oracle"):
        cfg = DTAILGANConfig.from_dict({"select_best": True})
    assert cfg.selection == "oracle"
    assert DTAILGANConfig.from_dict({"select_best": False}).selection == "final"
    assert np.isfinite(GAILConfig().trpo_max_kl)
