"""Selection of the reported policy (DESIGN §4.4): only `selection="oracle"` reads the
environment's success; "final", "demo_loss" and "demo_states" never do."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch
from controllers import collect

import dtail.eval as dtail_eval
from dtail.agents import GAIL, DTAILGANConfig, GAILConfig
from dtail.agents.core import demo_action_error, demo_state_distance
from dtail.eval import EvalResult

TINY = dict(n_envs=2, n_steps=32, n_epochs=2, batch_size=32, disc_batch_size=64)


@pytest.fixture(scope="module")
def demos():
    return collect("pendulum", 3, 0)


def _fake_evaluate(successes, states=None):
    """An `evaluate` whose success rates come from `successes` (one per call), and whose
    visited states come from `states` (one list of episodes per call) when it is asked to
    keep them."""
    it = iter(successes)
    seen = iter(states or [])

    def fake(policy, env_name, *, n_episodes, seed, physics=None, task=None, **kw):
        s = next(it)
        res = EvalResult.from_dict(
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
        if kw.get("keep_observations") and states is not None:
            res = dataclasses.replace(res, observations=tuple(next(seen)))
        return res

    return fake


def _trained(demos, monkeypatch, selection, successes, tensorboard_log=None, states=None) -> GAIL:
    monkeypatch.setattr(dtail_eval, "evaluate", _fake_evaluate(successes, states))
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


def _episodes(demos, offsets):
    """Per evaluation call, one episode: the first demonstration's states shifted by an
    offset (0: the demonstration itself)."""
    return [[np.asarray(demos[0].obs) + off] for off in offsets]


@pytest.mark.parametrize("selection", ["final", "demo_loss", "demo_states"])
def test_honest_selection_ignores_env_success(demos, monkeypatch, selection) -> None:
    states = _episodes(demos, [0.3, 0.2, 0.0, 0.4, 0.5, 0.6])
    a = _trained(demos, monkeypatch, selection, [0, 1, 0, 0, 1, 0], states=states)
    b = _trained(demos, monkeypatch, selection, [1, 0, 1, 1, 0, 1], states=states)
    for x, y in zip(_params(a), _params(b), strict=True):
        assert torch.equal(x, y)
    assert [h["success"] for h in a.history] != [h["success"] for h in b.history]
    if selection != "final":
        assert a.best is not None and a.best["selection"] == selection and a.best["restored"]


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


def test_demo_state_distance_measures_the_states_reached(demos) -> None:
    agent = GAIL("pendulum", demos, config=TINY, seed=0, verbose=0)
    obs = [np.asarray(t.obs) for t in demos]
    assert demo_state_distance(agent, 0, obs) == pytest.approx(0.0, abs=1e-12)
    near = demo_state_distance(agent, 0, [obs[0] + 0.05])
    far = demo_state_distance(agent, 0, [obs[0] + 0.5])
    assert 0 < near < far
    # an episode that stops early stays at its last state for the demonstrations' length
    short = demo_state_distance(agent, 0, [obs[0][:20]])
    assert short > 0
    x = agent.tasks.encode(obs[0][:20], 0)
    ref = agent.tasks.encode(obs[0], 0)
    per_step = [
        min(float(((x[min(t, 19)] - agent.tasks.encode(o, 0)[t]) ** 2).mean()) for o in obs)
        for t in range(len(ref))
    ]
    assert short == pytest.approx(np.mean(per_step), rel=1e-5)
    with pytest.raises(ValueError, match="at least one episode"):
        demo_state_distance(agent, 0, [])


def test_demo_states_selection_restores_the_policy_nearest_the_demonstrations(
    demos, monkeypatch, tmp_path
) -> None:
    """The evaluation nearest the demonstrations (the third: offset 0) is restored; its
    success (0 there, 1 at every other point) plays no part."""
    states = _episodes(demos, [0.3, 0.2, 0.0, 0.4, 0.5, 0.6])
    agent = _trained(demos, monkeypatch, "demo_states", [1, 1, 0, 1, 1, 1], tmp_path, states=states)
    assert agent.best is not None and agent.best["iteration"] == 3
    assert agent.best["score"] == pytest.approx(0.0, abs=1e-12)
    dist = [h["demo_state_distance"] for h in agent.history]
    assert dist[2] == min(dist) and sorted(dist[3:]) == dist[3:]
    agent.logger.close()
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = EventAccumulator(str(tmp_path))
    events.Reload()
    assert len(events.Scalars("train/selection/demo_states")) == 6
    assert len(events.Scalars("eval/pendulum/demo_state_distance")) == 6


def test_selection_config() -> None:
    with pytest.raises(ValueError, match="selection"):
        GAILConfig(selection="best")
    with pytest.raises(ValueError, match="eval_every"):
        GAILConfig(selection="demo_loss", eval_every=0)
    with pytest.raises(ValueError, match="eval_every"):
        GAILConfig(selection="demo_states", eval_every=0)
    with pytest.warns(DeprecationWarning, match="oracle"):
        cfg = DTAILGANConfig.from_dict({"select_best": True})
    assert cfg.selection == "oracle"
    assert DTAILGANConfig.from_dict({"select_best": False}).selection == "final"
    assert np.isfinite(GAILConfig().trpo_max_kl)
