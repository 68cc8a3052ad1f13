"""The core's continual agent (`dtail.agents.core.continual.ContinualAgent`) on its own, with
none of DTAIL-GAN's parts: phases and reviews, the `_begin_adaptation` hook, resuming mid-phase,
the anchor of the earlier tasks; and the PPO-only weights check of the core's config."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from controllers import collect

from dtail.adaptation import Bernoulli, Never
from dtail.agents import DAILGANConfig, DTAILGANConfig, GAILConfig, TAILGANConfig
from dtail.agents.core import AdversarialConfig, ContinualAgent
from dtail.experts import collect_demos, scripted_expert

TINY = dict(n_envs=2, n_steps=32, n_epochs=1, batch_size=32, disc_batch_size=64, eval_every=0)
STEPS = 64  # env steps of one TINY iteration


class Plain(ContinualAgent):
    """A continual agent that adds nothing but a record of its hook calls."""

    checkpoint_format = "tests.Plain"
    name = "plain"

    def _begin_adaptation(self, k: int) -> None:
        self.begun = [*getattr(self, "begun", []), k]
        self._make_anchor()


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    """One torch thread: the machine's cores are shared (and tiny networks gain nothing)."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="module")
def demos():
    return {
        "pendulum": collect("pendulum", 2, 0),
        "cartpole-continuous": collect("cartpole-continuous", 1, 100),
        "window-open": collect_demos(
            scripted_expert("window-open"), "window-open", n=1, seed=0, progress=False
        ),
    }


def make(demos) -> Plain:
    return Plain("pendulum", demos["pendulum"], config=AdversarialConfig(**TINY), seed=0, verbose=0)


def test_phases_reviews_and_resume(demos, tmp_path) -> None:
    cp = "cartpole-continuous"
    straight = make(demos)
    straight.train(STEPS)
    sched = Bernoulli(0.5, seed=2)
    straight.adapt(cp, demos[cp], schedule=sched, total_timesteps=STEPS * 6)
    assert straight.begun == [1]
    phase = straight.counters.phases["adapt"]
    assert phase.task_iterations == [sched.reviews, 6 - sched.reviews]
    assert straight.reviews_per_phase() == {"adapt": [sched.reviews]}
    assert straight.schedule_state == sched.state_dict()
    with pytest.raises(RuntimeError, match="already adapting"):
        straight.train(STEPS * 2)
    # stopped after 2 iterations, saved, loaded, continued: the same decisions, no new hook
    # call (the phase continues), and the same networks
    resumed = make(demos)
    resumed.train(STEPS)
    resumed.adapt(cp, demos[cp], schedule=Bernoulli(0.5, seed=2), total_timesteps=STEPS * 2)
    resumed.save(tmp_path / "mid.pt")
    resumed = Plain.load(tmp_path / "mid.pt", verbose=0)
    resumed.adapt(cp, demos[cp], schedule=Bernoulli(0.5, seed=2), total_timesteps=STEPS * 6)
    assert not hasattr(resumed, "begun")
    assert resumed.schedule_state == straight.schedule_state
    assert resumed.counters.phases["adapt"].task_iterations == phase.task_iterations
    for (k, v), (k2, v2) in zip(
        straight.policy.state_dict().items(), resumed.policy.state_dict().items(), strict=True
    ):
        assert k == k2 and torch.equal(v, v2), k


def test_anchor_layout_and_frozen_actors(demos, tmp_path) -> None:
    cp = "cartpole-continuous"
    agent = make(demos)
    agent.train(STEPS)
    agent.adapt(cp, demos[cp], schedule=Never(), total_timesteps=STEPS)
    # the two-task layout: the source's states (demos + own last rollout) and frozen head
    anchor = agent.anchor
    assert anchor is not None and set(anchor) == {"obs", "embedding", "generator"}
    n_demo = len(np.asarray(agent.source.buffer.obs))
    assert anchor["obs"].shape == (n_demo + STEPS, agent.max_obs)
    assert np.all(anchor["obs"][n_demo:, 3] == 0)  # pendulum's states padded to cartpole's 4
    # the frozen actor is the actor of the moment adaptation began, without gradients
    x = torch.from_numpy(anchor["obs"][:8])
    (frozen,) = agent._frozen_actors()
    assert all(not p.requires_grad for p in frozen.parameters())
    before = frozen(x)
    agent.adapt(cp, demos[cp], schedule=Never(), total_timesteps=STEPS * 3)  # the actor moves
    with torch.no_grad():
        now = agent.policy.head(0)(agent.policy.embedding(x))
    assert not torch.equal(now, before)
    assert torch.equal(agent._frozen_actors()[0](x), before)
    agent.save(tmp_path / "a.pt")
    loaded = Plain.load(tmp_path / "a.pt", verbose=0)
    np.testing.assert_array_equal(loaded.anchor["obs"], anchor["obs"])
    assert torch.equal(loaded._frozen_actors()[0](x), before)
    # a third task: a new anchor of both earlier tasks, task 1 under "more"
    wo = "window-open"
    loaded.adapt(wo, demos[wo], schedule=Never(), total_timesteps=STEPS)
    assert loaded.begun == [2] and len(loaded.anchor["more"]) == 1
    assert loaded.anchor["more"][0]["task"] == 1
    assert [e[0] for e in loaded._anchor_entries()] == [0, 1]
    assert loaded.anchor["obs"].shape[1] == loaded.max_obs == 39
    assert len(loaded._frozen_actors()) == 2


def test_ppo_loss_terms_refuse_trpo() -> None:
    with pytest.raises(ValueError, match="ppo_bc_weight and distill_weight are terms of the PPO"):
        DTAILGANConfig(learner="trpo", distill_weight=1.0)
    with pytest.raises(ValueError, match="are terms of the PPO loss"):
        DTAILGANConfig(learner="trpo", ppo_bc_weight=1.0)
    DTAILGANConfig(learner="trpo")  # zero weights: nothing to refuse
    DTAILGANConfig(learner="ppo", distill_weight=1.0, ppo_bc_weight=1.0)

    # every agent's config: TRPO's step reads no extra loss term, so the BC anchor is refused
    for cls in (AdversarialConfig, GAILConfig, TAILGANConfig, DAILGANConfig):
        with pytest.raises(ValueError, match="ppo_bc_weight is a term of the PPO loss; set it"):
            cls(learner="trpo", ppo_bc_weight=0.5)
        cls(learner="ppo", ppo_bc_weight=0.5)
