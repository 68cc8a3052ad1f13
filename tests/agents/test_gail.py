"""GAIL on the adversarial core: shapes, a tiny run that moves the discriminator, both
learners, Discrete actions, bit-exact resume, fine-tuning, bad input."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from controllers import collect

from dtail.agents import DTAILGAN, GAIL, DTAILGANConfig, GAILConfig

TINY = dict(n_envs=2, n_steps=64, n_epochs=2, batch_size=64, disc_batch_size=64, eval_every=0)


@pytest.fixture(scope="module")
def demos():
    return {
        "cartpole": collect("cartpole", 3, 0),
        "pendulum": collect("pendulum", 3, 0),
        "cartpole-continuous": collect("cartpole-continuous", 2, 100),
    }


def _params(agent: GAIL) -> dict[str, torch.Tensor]:
    out = {f"p.{k}": v.detach().clone() for k, v in agent.policy.state_dict().items()}
    for i, d in enumerate(agent.discriminators):
        out.update({f"d{i}.{k}": v.detach().clone() for k, v in d.state_dict().items()})
    return out


def test_discrete_policy_shapes_and_actions(demos) -> None:
    agent = GAIL("cartpole", demos["cartpole"], config=TINY, seed=0, verbose=0)
    assert agent.tasks.discrete and agent.max_act == 2
    assert agent.discriminators[0][0].in_features == 4 + 2  # state ⊕ one-hot action
    a, _ = agent.predict(np.zeros(4))
    assert a in (0, 1)
    batch, _ = agent.predict(np.zeros((5, 4)), deterministic=False)
    assert batch.shape == (5,) and set(batch.tolist()) <= {0, 1}
    x = agent.tasks.encode(np.zeros((6, 4), np.float32), 0)
    acts, lp, v = agent.policy.act(x, 0, agent.tasks.masks[0], np.random.default_rng(0))
    np.testing.assert_array_equal(acts.sum(1), 1.0)  # one-hot samples
    assert np.all(lp <= 0) and v.shape == (6,)
    dist = agent.policy.distribution(torch.from_numpy(x), 0, agent.tasks.masks[0])
    ref = torch.distributions.Categorical(logits=dist[0]).log_prob(torch.from_numpy(acts.argmax(1)))
    got = agent.policy.log_prob(dist, torch.from_numpy(acts), agent.tasks.masks[0])
    torch.testing.assert_close(got, ref)


@pytest.mark.parametrize("learner", ["ppo", "trpo"])
def test_tiny_run_on_cartpole_trains_the_discriminator(demos, learner) -> None:
    agent = GAIL(
        "cartpole", demos["cartpole"], config={**TINY, "learner": learner}, seed=0, verbose=0
    )
    first = agent._iterate(0, "train")
    for _ in range(5):
        last = agent._iterate(0, "train")
    assert last["disc/loss"] < first["disc/loss"]
    assert (last["disc/accuracy_expert"] + last["disc/accuracy_agent"]) / 2 > 0.6
    assert last["reward/mean_learned"] > 0  # softplus rewards
    for k, v in last.items():
        assert np.isfinite(v), k
    assert agent.env_steps == 6 * 2 * 64


def test_state_only_discriminator_ignores_the_actions(demos, tmp_path) -> None:
    cfg = {**TINY, "disc_input": "state"}
    agent = GAIL("pendulum", demos["pendulum"], config=cfg, seed=0, verbose=0)
    assert agent.discriminators[0][0].in_features == 3  # the state alone
    x = agent.tasks.encode(np.random.default_rng(0).standard_normal((8, 3)).astype(np.float32), 0)
    a1, a2 = np.full((8, 1), -0.9, np.float32), np.full((8, 1), 0.9, np.float32)
    d = agent.discriminators
    np.testing.assert_array_equal(d.logits(d.inputs(x, a1, 0), 0), d.logits(d.inputs(x, a2, 0), 0))
    first = agent._iterate(0, "train")
    for _ in range(5):
        last = agent._iterate(0, "train")
    assert last["disc/loss"] < first["disc/loss"]
    agent.save(tmp_path / "s.pt")
    back = GAIL.load(tmp_path / "s.pt")
    assert back.config.disc_input == "state"
    np.testing.assert_array_equal(back.discriminators.logits(x, 0), d.logits(x, 0))
    with pytest.raises(ValueError, match="agent_pairs 'rollout'"):
        GAILConfig(disc_input="state", agent_pairs="both")
    with pytest.raises(ValueError, match="gen_adv_weight > 0"):
        DTAILGANConfig(disc_input="state", gen_adv_weight=0.1)


def test_reward_normalization_scales_by_the_return_std(demos) -> None:
    agent = GAIL("cartpole", demos["cartpole"], config=TINY, seed=0, verbose=0)
    rew = np.full((64, 2), 2.0, np.float32)
    starts = np.zeros((64, 2), np.float32)
    starts[0] = 1.0
    out = agent._normalized(0, rew, starts)
    assert out.shape == rew.shape and np.all(out > 0) and np.allclose(out, out[0, 0])
    assert 0 < out[0, 0] < 2.0  # divided by the std of returns that grow along the rollout
    st = agent._reward_stats[0]
    assert st["count"] > 128 and st["var"] > 0


def test_trpo_step_respects_the_trust_region(demos) -> None:
    agent = GAIL(
        "pendulum",
        demos["pendulum"],
        config={**TINY, "learner": "trpo", "trpo_max_kl": 0.005},
        seed=0,
        verbose=0,
    )
    for _ in range(3):
        stats = agent._iterate(0, "train")
        assert 0.0 <= stats["trpo/approx_kl"] <= 0.005 + 1e-6


def test_trpo_entropy_bonus_widens_the_policy(demos) -> None:
    """`ent_coef` > 0 enters TRPO's surrogate (it was PPO's only): with a large weight the
    steps raise the policy's entropy, which the same run without it does not."""
    ents = {}
    for w in (0.0, 1.0):
        cfg = {**TINY, "learner": "trpo", "trpo_max_kl": 0.01, "ent_coef": w}
        agent = GAIL("pendulum", demos["pendulum"], config=cfg, seed=0, verbose=0)
        start = float(agent.policy.log_std.detach().sum())
        for _ in range(3):
            stats = agent._iterate(0, "train")
            assert 0.0 <= stats["trpo/approx_kl"] <= 0.01 + 1e-6
        ents[w] = (float(agent.policy.log_std.detach().sum()) - start, stats["trpo/entropy"])
    assert ents[1.0][0] > 0.05 and ents[1.0][0] > ents[0.0][0] + 0.05, ents
    assert ents[1.0][1] > ents[0.0][1], ents


def test_linear_schedule_shrinks_the_trpo_trust_region(demos) -> None:
    """`lr_schedule: linear` scales TRPO's KL bound with the rates: the steps of a run's
    second half stay inside the shrunken region, the constant schedule's do not shrink."""
    kls = {}
    for schedule in ("constant", "linear"):
        cfg = {**TINY, "learner": "trpo", "trpo_max_kl": 0.01, "lr_schedule": schedule}
        agent = GAIL("pendulum", demos["pendulum"], config=cfg, seed=0, verbose=0)
        seen = []
        original = agent._iterate

        def spy(c, phase, original=original, agent=agent, seen=seen):
            stats = original(c, phase)
            seen.append((agent._step_scale, stats["trpo/approx_kl"]))
            return stats

        agent._iterate = spy
        agent.train(5 * 2 * 64)  # five iterations of 2 envs x 64 steps
        kls[schedule] = seen
    assert [s for s, _ in kls["constant"]] == [1.0] * 5
    assert [s for s, _ in kls["linear"]] == pytest.approx([1.0, 0.8, 0.6, 0.4, 0.2])
    for scale, kl in kls["linear"]:
        assert 0.0 <= kl <= 0.01 * scale + 1e-6
    assert kls["linear"][0][1] == pytest.approx(kls["constant"][0][1])  # same first step
    assert kls["linear"][-1][1] < 0.5 * min(k for _, k in kls["constant"])


@pytest.mark.parametrize(
    "extra",
    [
        {},
        {"normalize_reward": True},
        {"learner": "trpo", "trpo_bc_weight": 0.2},
    ],
    ids=["plain", "normalized", "trpo_bc"],
)
def test_checkpoint_resumes_bit_exactly(demos, tmp_path, extra) -> None:
    cfg = {**TINY, **extra}
    straight = GAIL("cartpole", demos["cartpole"], config=cfg, seed=3, verbose=0)
    straight.train(128 * 4)
    resumed = GAIL("cartpole", demos["cartpole"], config=cfg, seed=3, verbose=0)
    resumed.train(128 * 2)
    resumed.save(tmp_path / "g.pt")
    resumed = GAIL.load(tmp_path / "g.pt", verbose=0)
    resumed.train(128 * 4)
    a, b = _params(straight), _params(resumed)
    assert a.keys() == b.keys()
    for k in a:
        assert torch.equal(a[k], b[k]), k
    assert straight.counters.phases["train"].env_steps == resumed.env_steps == 512


def test_finetune_learns_a_second_task_in_the_padded_network(demos) -> None:
    agent = GAIL("pendulum", demos["pendulum"], config=TINY, seed=0, verbose=0)
    agent.train(128)
    before = agent.predict(np.zeros((4, 3), np.float32), task=0)[0]
    agent.finetune("cartpole-continuous", demos["cartpole-continuous"], total_timesteps=128)
    assert agent.max_obs == 4 and len(agent.discriminators) == 2
    assert agent.counters.phases["finetune"].env_steps == 128
    after = agent.predict(np.zeros((4, 3), np.float32), task=0)[0]
    assert not np.allclose(before, after)  # no review: the first task moves
    with pytest.raises(ValueError, match="already fine-tunes"):
        agent.finetune("pendulum", demos["pendulum"], total_timesteps=64)


@pytest.mark.parametrize("cls", [GAIL, DTAILGAN])
def test_bc_pretraining_starts_from_a_bc_fit_once(demos, tmp_path, cls) -> None:
    """`anchor_pretrain_epochs` (the core's): BC on the first task's demonstrations before
    the first iteration only; a checkpoint records it and a resumed agent skips it."""
    d = demos["pendulum"]
    obs, act = d[0].obs[:-1], np.clip(d[0].acts, -2, 2)

    def err(agent) -> float:
        return float(np.mean((agent.predict(obs, deterministic=True)[0] - act) ** 2))

    pre = {"anchor_pretrain_epochs": 40, "anchor_pretrain_lr_schedule": "linear"}
    plain = cls("pendulum", d, config=TINY, seed=0, verbose=0)
    agent = cls("pendulum", d, config={**TINY, **pre}, seed=0, verbose=0)
    assert not agent.bc_pretrained and err(agent) == pytest.approx(err(plain))
    agent.train(128)
    plain.train(128)
    assert agent.bc_pretrained and not plain.bc_pretrained
    assert err(agent) < 0.5 * err(plain), (err(agent), err(plain))
    agent.save(tmp_path / "a.pt")
    loaded = cls.load(tmp_path / "a.pt", verbose=0)
    assert loaded.bc_pretrained
    before = {k: v.clone() for k, v in loaded.policy.state_dict().items()}
    loaded._pretrain_bc(0)  # already done: a no-op
    for k, v in loaded.policy.state_dict().items():
        assert torch.equal(v, before[k]), k
    with pytest.raises(ValueError, match="anchor_pretrain_lr_schedule"):
        cls("pendulum", d, config={**TINY, "anchor_pretrain_lr_schedule": "cosine"}, seed=0)
    with pytest.raises(ValueError, match="anchor_pretrain_epochs"):
        cls("pendulum", d, config={**TINY, "anchor_pretrain_epochs": -1}, seed=0)


def test_trpo_bc_term_holds_a_bc_fit_that_plain_trpo_drifts_from(demos) -> None:
    """`trpo_bc_weight` (DAPG's term): the demonstrations' log-likelihood enters TRPO's
    surrogate, so after the same BC pre-training and iterations the policy stays closer to
    the demonstrated actions than without it, every step stays in the trust region, and the
    term is logged; `trpo_bc_schedule: linear` takes it to 0 by the end of the phase."""
    d = demos["pendulum"]
    obs, act = d[0].obs[:-1], np.clip(d[0].acts, -2, 2)

    def err(agent) -> float:
        return float(np.mean((agent.predict(obs, deterministic=True)[0] - act) ** 2))

    base = {**TINY, "learner": "trpo", "trpo_max_kl": 0.05, "anchor_pretrain_epochs": 40}
    errs, logged = {}, {}
    for w in (0.0, 1.0):
        agent = GAIL("pendulum", d, config={**base, "trpo_bc_weight": w}, seed=0, verbose=0)
        agent._pretrain_bc(0)
        start = err(agent)
        for _ in range(8):
            stats = agent._iterate(0, "train")
            assert 0.0 <= stats["trpo/approx_kl"] <= 0.05 + 1e-6
        errs[w], logged[w] = err(agent) - start, stats
    assert "trpo/demo_objective" in logged[1.0] and "trpo/demo_objective" not in logged[0.0]
    assert errs[1.0] < 0.5 * errs[0.0], errs
    agent = GAIL(
        "pendulum",
        d,
        config={**base, "trpo_bc_weight": 1.0, "trpo_bc_schedule": "linear"},
        seed=0,
        verbose=0,
    )
    seen = []
    original = agent._trpo_demo_objective

    def spy(c, phase, original=original, seen=seen):
        term = original(c, phase)
        seen.append(None if term is None else agent._remaining)
        return term

    agent._trpo_demo_objective = spy
    agent.train(5 * 2 * 64)
    assert seen == pytest.approx([1.0, 0.8, 0.6, 0.4, 0.2])
    agent._remaining = 0.0
    assert original(0, "source") is None  # decayed to 0: no term
    for bad, match in (
        ({"trpo_bc_weight": -1.0}, "trpo_bc_weight must be >= 0"),
        ({"trpo_bc_schedule": "cosine"}, "trpo_bc_schedule"),
        ({"learner": "ppo", "trpo_bc_weight": 0.5}, "term of TRPO's surrogate"),
    ):
        with pytest.raises(ValueError, match=match):
            GAILConfig(**{**base, **bad})


def test_trpo_bc_term_mse_form_moves_the_mean_and_leaves_sigma(demos) -> None:
    """`trpo_bc_form: mse`: the term is −w · mean ‖μ(s) − a‖², so its gradient reaches the
    mean's parameters and not log σ (DAPG's log-likelihood form reaches both), and it too
    holds a BC fit that plain TRPO drifts from."""
    d = demos["pendulum"]
    obs, act = d[0].obs[:-1], np.clip(d[0].acts, -2, 2)
    base = {**TINY, "learner": "trpo", "trpo_max_kl": 0.05, "anchor_pretrain_epochs": 40}
    grads = {}
    for form in ("log_prob", "mse"):
        cfg = {**base, "trpo_bc_weight": 1.0, "trpo_bc_form": form}
        agent = GAIL("pendulum", d, config=cfg, seed=0, verbose=0)
        term = agent._trpo_demo_objective(0, "source")
        assert term is not None
        agent.policy.zero_grad()
        term().backward()
        log_std = agent.policy.log_std.grad
        mean = [p.grad for p in agent.policy.embedding.parameters()]
        grads[form] = (
            0.0 if log_std is None else float(log_std.abs().sum()),
            sum(float(g.abs().sum()) for g in mean if g is not None),
        )
    assert grads["log_prob"][0] > 0 and grads["mse"][0] == 0.0, grads
    assert grads["mse"][1] > 0, grads

    def drift(w: float) -> float:
        cfg = {**base, "trpo_bc_weight": w, "trpo_bc_form": "mse"}
        agent = GAIL("pendulum", d, config=cfg, seed=0, verbose=0)
        agent._pretrain_bc(0)
        start = float(np.mean((agent.predict(obs, deterministic=True)[0] - act) ** 2))
        for _ in range(8):
            agent._iterate(0, "train")
        end = float(np.mean((agent.predict(obs, deterministic=True)[0] - act) ** 2))
        return end - start

    assert drift(1.0) < 0.5 * drift(0.0)
    with pytest.raises(ValueError, match="trpo_bc_form"):
        GAILConfig(**{**base, "trpo_bc_weight": 1.0, "trpo_bc_form": "l2"})


def test_bad_input(demos, tmp_path) -> None:
    with pytest.raises(ValueError, match="learner"):
        GAILConfig(learner="sac")
    with pytest.raises(ValueError, match="unknown GAIL config keys"):
        GAIL("cartpole", demos["cartpole"], config={"learning_rate": 1.0}, seed=0)
    with pytest.raises(ValueError, match=r"obs \(T\+1, 3\).*obs \(T\+1, 4\)"):
        GAIL("cartpole", demos["pendulum"], seed=0)
    with pytest.raises(ValueError, match="at least one trajectory"):
        GAIL("cartpole", demos["cartpole"][:0], seed=0)
    traj = demos["pendulum"][0]
    bad = np.array(traj.obs)
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match=r"NaN|finite"):
        from dataclasses import replace

        from dtail.data import Demonstrations

        GAIL("pendulum", Demonstrations([replace(traj, obs=bad)]), seed=0)
    agent = GAIL("cartpole", demos["cartpole"], config=TINY, seed=0, verbose=0)
    agent.save(tmp_path / "g.pt")
    with pytest.raises(ValueError, match="GAIL checkpoint, not a DTAIL-GAN one"):
        DTAILGAN.load(tmp_path / "g.pt")
    with pytest.raises(TypeError, match="GAILConfig"):
        GAIL("cartpole", demos["cartpole"], config=3, seed=0)  # type: ignore[arg-type]
