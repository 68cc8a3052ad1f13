"""Absorbing states (`AlignmentConfig.absorbing`, DAC) and the reward kinds' signs: the
rollout marks terminations (not truncations), ℓ_abs is the maximum-likelihood logit of the
absorbing state, each terminal step earns γ/(1 − γ)·r(ℓ_abs), DAIL-GAN and TAIL-GAN resume
with their counts bit-exactly, and the defaults do not change."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from controllers import collect

from dtail import rewards
from dtail.agents import DAILGAN, TAILGAN
from dtail.agents.core.alignment import absorbing_logit
from dtail.agents.core.rollout import with_absorbing

TINY = dict(
    n_envs=2,
    n_steps=64,
    batch_size=64,
    disc_batch_size=64,
    eval_every=0,
    trpo_cg_iters=5,
    trpo_critic_epochs=2,
)


@pytest.fixture(scope="module")
def demos():
    return {
        "pendulum": collect("pendulum", 3, 0),
        "cartpole-continuous": collect("cartpole-continuous", 2, 0),
    }


def test_reward_kinds_have_their_signs() -> None:
    ell = np.linspace(-30, 30, 61, dtype=np.float32)
    gail, airl, logd = (rewards.from_logits(ell, k) for k in ("gail", "airl", "logd"))
    assert np.all(gail > 0) and np.all(logd < 0)
    np.testing.assert_allclose(airl, ell)
    np.testing.assert_allclose(
        logd, np.log(1 / (1 + np.exp(-ell.astype(np.float64)))), rtol=1e-5, atol=1e-6
    )
    np.testing.assert_allclose(gail - (-logd), ell, atol=1e-5)  # log D − log(1 − D) = ℓ
    np.testing.assert_allclose(logd, rewards._reference(ell, "logd"), rtol=1e-6, atol=1e-6)
    t = rewards.from_logits(torch.from_numpy(ell), "logd")
    assert isinstance(t, torch.Tensor)
    np.testing.assert_array_equal(t.numpy(), logd)


def test_absorbing_logit_is_the_log_ratio_of_termination_rates() -> None:
    assert absorbing_logit(0, 0, 0, 0) == 0.0  # no data: D can't tell
    assert absorbing_logit(0, 15_000, 0, 300_000) == 0.0  # no side ever ended (Meta-World)
    assert absorbing_logit(10, 1000, 10, 1000) == pytest.approx(0.0)
    # an expert that never terminates against a learner that ends every 20 steps
    ell = absorbing_logit(0, 4000, 200, 4000)
    assert ell == pytest.approx(np.log(0.5 / 4001) - np.log(200.5 / 4001))
    assert ell < -5
    assert absorbing_logit(200, 4000, 0, 4000) == pytest.approx(-ell)


def test_terminal_steps_earn_the_absorbing_value_forever() -> None:
    class Ro:
        terminated = np.array([[0, 1], [0, 0], [1, 0]], np.float32)

    rew = np.ones((3, 2), np.float32)
    out = with_absorbing(rew, Ro(), -0.5, gamma=0.9, scale=2.0)  # type: ignore[arg-type]
    np.testing.assert_allclose(out, [[1, 1 - 9.0], [1, 1], [1 - 9.0, 1]], rtol=1e-6)


def test_rollouts_mark_terminations_not_truncations(demos) -> None:
    cfg = {**TINY, "absorbing": True}
    dail = DAILGAN("pendulum", demos["pendulum"], "cartpole", config=cfg, seed=0)
    ro = dail._roll_out(0)  # random CartPole: ~20-step episodes that end by falling
    assert ro.terminated.sum() > 2
    assert np.all(ro.truncated_value[ro.terminated > 0] == 0)
    # each terminated step starts a new episode at the next step
    t, e = np.nonzero(ro.terminated[:-1])
    assert np.all(ro.episode_starts[t + 1, e] == 1)
    pend = DAILGAN("cartpole", collect("cartpole", 2, 0), "pendulum", config=cfg, seed=0)
    cfg_long = {**cfg, "n_steps": 256}
    pend = DAILGAN("cartpole", collect("cartpole", 2, 0), "pendulum", config=cfg_long, seed=0)
    ro = pend._roll_out(0)  # pendulum's episodes only end by the 200-step time limit
    assert ro.terminated.sum() == 0 and np.count_nonzero(ro.truncated_value) == 2


def test_dail_absorbing_reward_punishes_ending_when_the_expert_never_ends(demos) -> None:
    cfg = {**TINY, "absorbing": True, "reward_kind": "airl", "normalize_reward": False}
    agent = DAILGAN("pendulum", demos["pendulum"], "cartpole", config=cfg, seed=0)
    assert agent.terminal_counts.experts == [[0.0, 600.0]]  # 3 pendulum demos, 200 steps each
    assert agent.terminal_counts.logit() == 0.0
    ro = agent._roll_out(0)
    agent._update_discriminator(0, ro)
    ell = agent.terminal_counts.logit()
    assert ell < -2  # the learner terminated, the expert never does
    rew = agent._learned_reward(0, ro)
    logits = agent.alignment.logits(ro.flat("inputs"), ro.flat("actions"), 1)
    base = logits.reshape(ro.inputs.shape[:2]) + agent._gamma(0) * ro.truncated_value
    g = agent._gamma(0)
    np.testing.assert_allclose(rew, base + ro.terminated * ell * g / (1 - g), rtol=1e-5, atol=1e-5)
    # the control's D never trains: its absorbing logit stays at "can't tell"
    control = DAILGAN(
        "pendulum", demos["pendulum"], "cartpole", config={**cfg, "disc_updates": 0}, seed=0
    )
    control._update_discriminator(0, control._roll_out(0))
    assert control.terminal_counts.logit() == 0.0


@pytest.mark.parametrize("normalize", [False, True])
def test_hold_pays_each_ending_its_own_reward_forever(demos, normalize) -> None:
    """`absorbing_value: hold`: a terminal step is worth its own transition's reward held
    forever, r/(1 − γ) in all; no count enters, and every other step is unchanged."""
    cfg = {**TINY, "absorbing": True, "absorbing_value": "hold", "normalize_reward": normalize}
    agent = DAILGAN("pendulum", demos["pendulum"], "cartpole", config=cfg, seed=0)
    ro = agent._roll_out(0)
    agent._update_discriminator(0, ro)
    assert agent.terminal_counts.logit() < -2 and ro.terminated.sum() > 2
    twin = DAILGAN(
        "pendulum",
        demos["pendulum"],
        "cartpole",
        config={**cfg, "absorbing": False, "absorbing_value": "counts"},
        seed=0,
    )
    twin.alignment.load_state_dict(agent.alignment.state_dict())
    plain = twin._learned_reward(0, ro) - twin._gamma(0) * ro.truncated_value
    rew = agent._learned_reward(0, ro) - agent._gamma(0) * ro.truncated_value
    g = agent._gamma(0)
    end = ro.terminated > 0
    np.testing.assert_allclose(rew[~end], plain[~end], rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(rew[end], plain[end] / (1 - g), rtol=1e-4, atol=1e-5)
    with pytest.raises(ValueError, match="absorbing_value"):
        DAILGAN("pendulum", demos["pendulum"], "cartpole", config={**cfg, "absorbing_value": "x"})
    with pytest.raises(ValueError, match="set absorbing: true"):
        DAILGAN("pendulum", demos["pendulum"], "cartpole", config={**cfg, "absorbing": False})


@pytest.mark.parametrize("value", ["counts", "hold"])
def test_tail_absorbing_mixes_both_discriminators(demos, value) -> None:
    """counts: a terminal step earns γ/(1 − γ)·r_abs with r_abs mixed from both absorbing
    logits; hold: γ/(1 − γ)·its own mixed reward."""
    cfg = {**TINY, "absorbing": True, "reward_kind": "airl", "normalize_reward": False}
    agent = TAILGAN(
        "pendulum",
        demos["pendulum"],
        "cartpole-continuous",
        demos["cartpole-continuous"],
        config={**cfg, "absorbing_value": value},
        seed=0,
    )
    ro = agent._roll_out(1)
    agent._update_discriminator(1, ro)
    counts = agent.terminal_counts
    assert len(counts.experts) == 2 and counts.logit(0) < -2 and counts.logit(1) < -2
    assert ro.terminated.sum() > 2
    beta, g = agent.config.target_weight, agent._gamma(1)
    r_align, r_target = agent._rewards(ro)
    assert r_target is not None
    step = ((1 - beta) * r_align + beta * r_target).reshape(ro.inputs.shape[:2])
    r_abs = (1 - beta) * counts.logit(0) + beta * counts.logit(1) if value == "counts" else step
    want = step + ro.terminated * r_abs * g / (1 - g) + g * ro.truncated_value
    np.testing.assert_allclose(agent._learned_reward(1, ro), want, rtol=1e-5, atol=1e-4)


def _params(agent) -> list[torch.Tensor]:
    return [p.detach().clone() for p in [*agent.policy.parameters(), *agent.alignment.parameters()]]


@pytest.mark.parametrize("kind", ["dail", "tail"])
def test_absorbing_runs_resume_bit_exactly(demos, tmp_path, kind) -> None:
    cfg = {**TINY, "absorbing": True, "reward_kind": "logd"}

    def make():
        if kind == "dail":
            return DAILGAN("pendulum", demos["pendulum"], "cartpole", config=cfg, seed=2)
        return TAILGAN(
            "pendulum",
            demos["pendulum"],
            "cartpole-continuous",
            demos["cartpole-continuous"],
            config=cfg,
            seed=2,
        )

    cls = DAILGAN if kind == "dail" else TAILGAN
    straight = make().train(128 * 3)
    resumed = make().train(128)
    resumed.save(tmp_path / "a.pt")
    resumed = cls.load(tmp_path / "a.pt").train(128 * 3)
    assert straight.terminal_counts.learner == resumed.terminal_counts.learner
    assert straight.terminal_counts.learner[0] > 0
    for a, b in zip(_params(straight), _params(resumed), strict=True):
        assert torch.equal(a, b)


def test_without_absorbing_states_an_ending_is_worth_nothing(demos) -> None:
    """absorbing=False (the thesis): the terminal step earns nothing extra, so the learned
    reward is the same whatever the counts say; ours (the default) is absorbing=True."""
    assert DAILGAN("pendulum", demos["pendulum"], "cartpole", config=TINY).config.absorbing
    cfg = {**TINY, "absorbing": False}
    agent = DAILGAN("pendulum", demos["pendulum"], "cartpole", config=cfg, seed=0)
    ro = agent._roll_out(0)
    assert ro.terminated.sum() > 0
    before = agent._learned_reward(0, ro)
    agent.terminal_counts.learner = [1e6, 1e6]
    agent._reward_stats.clear()
    np.testing.assert_array_equal(agent._learned_reward(0, ro), before)


def test_untrained_networks_still_count_terminations(demos) -> None:
    cfg = {**TINY, "absorbing": True, "train_networks": False}
    agent = DAILGAN("pendulum", demos["pendulum"], "cartpole", config=cfg, seed=0)
    before = [p.detach().clone() for p in agent.alignment.parameters()]
    agent.train(128 * 2)
    assert agent.terminal_counts.learner[0] > 0 and agent.terminal_counts.logit() < -2
    for a, b in zip(before, agent.alignment.parameters(), strict=True):
        assert torch.equal(a, b)
