"""DAIL-GAN and the feature-alignment machinery: shapes, the sign of every loss term,
time-aligned pairing across horizons, gradients through the discrete relaxation, tiny runs
into a Discrete learner domain (CartPole, Acrobot), bit-exact resume and bad input."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import torch
from acrobot_controller import collect_acrobot
from benchmark_scripts import load_script, run_main
from controllers import collect

from dtail import rewards
from dtail.agents import DAILGAN, GAIL, DAILGANConfig
from dtail.agents.core.alignment import (
    AlignmentNetworks,
    CollapseWatch,
    DomainSpec,
    aligned_steps,
    sample_aligned_rows,
    variance_floor,
)
from dtail.agents.core.discriminator import discriminator_step
from dtail.data import ReplayBuffer, ReplaySample

TINY = dict(
    n_envs=2,
    n_steps=64,
    batch_size=64,
    disc_batch_size=64,
    eval_every=0,
    trpo_cg_iters=5,
    trpo_critic_epochs=2,
)
PENDULUM = DomainSpec(3, 1, False, 200)
CARTPOLE = DomainSpec(4, 2, True, 500)


@pytest.fixture(scope="module")
def demos():
    return {"pendulum": collect("pendulum", 3, 0), "cartpole": collect("cartpole", 2, 0)}


def _batch(spec: DomainSpec, n: int, rng: np.random.Generator, shift: float = 0.0):
    x = torch.from_numpy(rng.standard_normal((n, spec.obs_dim)).astype(np.float32) + shift)
    if spec.discrete:
        a = torch.eye(spec.act_dim)[torch.from_numpy(rng.integers(0, spec.act_dim, n))]
    else:
        a = torch.from_numpy(rng.uniform(-1, 1, (n, spec.act_dim)).astype(np.float32))
    return x, a


def _rows(x: torch.Tensor, act: torch.Tensor) -> ReplaySample:
    """States and actions as replay rows (the other fields zero), for `AlignmentNetworks.update`."""
    z, i = np.zeros(len(x), np.float32), np.zeros(len(x), np.int64)
    return ReplaySample(x.numpy(), act.numpy(), z, x.numpy(), z, i, i, i)


def _nets(
    inputs: str = "pad", size: str = "low", seed: int = 0, lr: float = 1e-2
) -> AlignmentNetworks:
    torch.manual_seed(seed)
    return AlignmentNetworks(
        [PENDULUM, CARTPOLE], learner=1, size=size, inputs=inputs, lr=lr, tau=0.5
    )


@pytest.mark.parametrize("inputs", ["pad", "per_domain"])
@pytest.mark.parametrize(("size", "f_dim", "g_hidden"), [("low", 16, 32), ("high", 64, 128)])
def test_network_shapes(inputs, size, f_dim, g_hidden) -> None:
    nets = _nets(inputs, size)
    rng = np.random.default_rng(0)
    widths = [lin.in_features for lin in nets.feature.input_layers]
    assert widths == ([4 + 2] if inputs == "pad" else [3 + 1, 4 + 2])
    for d, spec in enumerate((PENDULUM, CARTPOLE)):
        f = nets.feature(*_batch(spec, 5, rng), d)
        assert f.shape == (5, f_dim)
    assert nets.generator.net[0].out_features == g_hidden
    a = nets.generator(torch.zeros(7, f_dim), torch.zeros(7, 2))
    assert a.shape == (7, 2)
    torch.testing.assert_close(a.sum(1), torch.ones(7))  # a relaxed one-hot
    assert nets.disc(torch.zeros(3, f_dim)).shape == (3, 1)
    with pytest.raises(ValueError, match="domain 0 takes states"):
        nets.feature(*_batch(CARTPOLE, 2, rng), 0)


def test_agent_networks_and_learner_policy(demos) -> None:
    agent = DAILGAN("pendulum", demos["pendulum"], "cartpole", config=TINY)
    assert agent.policy.discrete and agent.max_obs == 4 and agent.max_act == 2
    assert agent.learner.demos is None and agent.learner.buffer is None
    assert agent.expert.ref.name == "pendulum" and agent.expert.buffer is not None
    assert agent.alignment.feature.input_layers[0].in_features == 4 + 2
    a, _ = agent.predict(np.zeros(4))
    assert a in (0, 1)
    high = DAILGAN(
        "pendulum", demos["pendulum"], "cartpole", config={**TINY, "size": "high"}, seed=1
    )
    assert high.alignment.disc[0].out_features == 128
    # learner states: normalized by the observation space's finite bounds (x, θ), raw else
    x = agent.tasks.encode(np.array([[4.8, 3.0, 0.2095, -2.0]], np.float32), 0)
    np.testing.assert_allclose(x, [[1.0, 3.0, 0.5, -2.0]], rtol=1e-3)  # bound 2 × 12°


def test_disc_accuracy_rises_under_its_step() -> None:
    nets = _nets()
    rng = np.random.default_rng(1)
    e, a = (*_batch(PENDULUM, 128, rng, 1.0), 0), (*_batch(CARTPOLE, 128, rng, -1.0), 1)

    def accuracy() -> float:
        with torch.no_grad():
            le, la = nets.disc(nets.feature(*e)), nets.disc(nets.feature(*a))
        return float(((le > 0).float().mean() + (la < 0).float().mean()) / 2)

    before = [p.detach().clone() for p in nets.feature.parameters()]
    first = nets.disc_step(e, a)
    for _ in range(30):
        last = nets.disc_step(e, a)
    assert last["disc/loss"] < first["disc/loss"]
    assert accuracy() > 0.9
    for p, q in zip(before, nets.feature.parameters(), strict=True):
        assert torch.equal(p, q)  # D's step leaves F alone


def test_balance_rule_skips_a_winning_discriminator() -> None:
    """`disc_max_accuracy`: once D separates the round's rows better than the bound, D's
    step and F's adversarial part are skipped (`disc/skipped` 1) and D stays as it is; below
    the bound (here: a fresh round with the bound at 1) the round trains D as before."""
    nets = _nets()
    rng = np.random.default_rng(1)
    e, a = (*_batch(PENDULUM, 128, rng, 1.0), 0), (*_batch(CARTPOLE, 128, rng, -1.0), 1)
    for _ in range(30):
        nets.disc_step(e, a)
    assert nets.accuracy(e, a) > 0.9

    ex, ag = _rows(*e[:2]), _rows(*a[:2])
    keep = np.ones(128, dtype=bool)
    d_before = [p.detach().clone() for p in nets.disc.parameters()]
    f_before = [p.detach().clone() for p in nets.feature.parameters()]
    kw = {"lam": 0.0, "gumbel": None, "grad_penalty": 0.0, "max_grad_norm": None}
    stats = nets.update(ex, 0, ag, ag, keep, **kw, max_accuracy=0.8)
    assert stats["disc/skipped"] == 1.0
    for p, q in zip(d_before, nets.disc.parameters(), strict=True):
        assert torch.equal(p, q)
    for p, q in zip(f_before, nets.feature.parameters(), strict=True):
        assert torch.equal(p, q)  # λ = 0: F's only loss was the skipped BCE
    stats = nets.update(ex, 0, ag, ag, keep, **kw)
    assert stats["disc/skipped"] == 0.0
    assert any(not torch.equal(p, q) for p, q in zip(d_before, nets.disc.parameters(), strict=True))
    # the core's discriminator step (GAIL, DTAIL-GAN) obeys the same bound
    disc, opt = nets.disc, nets.optimizers["disc"]
    f_e, f_a = nets.feature(*e).detach(), nets.feature(*a).detach()
    before = [p.detach().clone() for p in disc.parameters()]
    assert discriminator_step(disc, opt, f_e, f_a, max_accuracy=0.8)["disc/skipped"] == 1.0
    assert all(torch.equal(p, q) for p, q in zip(before, disc.parameters(), strict=True))
    assert discriminator_step(disc, opt, f_e, f_a)["disc/skipped"] == 0.0
    with pytest.raises(ValueError, match="disc_max_accuracy must lie in"):
        DAILGANConfig(disc_max_accuracy=0.3)


def test_feature_step_ascends_the_likelihood_and_descends_alignment() -> None:
    nets = _nets()
    rng = np.random.default_rng(2)
    e, a = (*_batch(PENDULUM, 128, rng), 0), (*_batch(CARTPOLE, 128, rng), 1)
    xp, rows = _batch(CARTPOLE, 128, rng)[0], torch.arange(128)
    g_before = [p.detach().clone() for p in nets.generator.parameters()]
    adv = [nets.feature_step(e, a, xp, rows, lam=0.0, gumbel=None)["align/feature_adv"]]
    for _ in range(20):
        adv.append(nets.feature_step(e, a, xp, rows, lam=0.0, gumbel=None)["align/feature_adv"])
    assert adv[-1] < adv[0]  # F makes D's BCE smaller: it ascends D's log-likelihood
    lf = [nets.feature_step(e, a, xp, rows, lam=100.0, gumbel=None)["align/L_F"]]
    for _ in range(20):
        lf.append(nets.feature_step(e, a, xp, rows, lam=100.0, gumbel=None)["align/L_F"])
    assert lf[-1] < lf[0]  # and, weighted by λ, pulls the paired features together
    for p, q in zip(g_before, nets.generator.parameters(), strict=True):
        assert torch.equal(p, q)  # F's step leaves G alone


def test_variance_floor_keeps_f_from_collapsing_under_the_alignment_loss() -> None:
    """Under F's step (BCE + λ·L_F) the features shrink towards a constant; with `spread` μ > 0 the
    variance floor holds them apart; the floor is ~1 for constant features, 0 at std ≥ 1."""
    assert variance_floor(torch.zeros(64, 8)) == pytest.approx(0.99, abs=1e-3)
    wide = torch.from_numpy(np.random.default_rng(0).standard_normal((4096, 8)) * 3.0).float()
    assert variance_floor(wide) == 0.0
    rng = np.random.default_rng(3)
    e, a = (*_batch(PENDULUM, 256, rng), 0), (*_batch(CARTPOLE, 256, rng), 1)
    xp, rows = _batch(CARTPOLE, 256, rng)[0], torch.arange(256)
    start, stds = None, {}
    for mu in (0.0, 1.0):
        nets = _nets(seed=1)
        for _ in range(60):
            s = nets.feature_step(e, a, xp, rows, lam=1.0, gumbel=None, spread=mu)
            start = start or s["align/feature_std"]
        stds[mu] = s["align/feature_std"]
    assert stds[0.0] < start / 10  # the collapse: L_F drives F to a constant
    assert stds[1.0] > 10 * stds[0.0] and stds[1.0] > start  # the floor holds them apart
    with pytest.raises(ValueError, match="feature_spread must be >= 0"):
        DAILGANConfig.from_dict({"feature_spread": -1.0})


def test_collapse_watch_warns_once_after_a_streak_of_collapsed_updates() -> None:
    """Collapsed: a tiny feature std *and* D at chance, `updates` times in a row; a healthy
    update resets the streak, and it warns once."""
    chance = 2 * np.log(2)
    dead = {"align/feature_std": 0.001, "align/feature_adv": chance + 0.001}
    watch = CollapseWatch(updates=3)
    for stats in (dead, dead, {"align/feature_std": 0.1, "align/feature_adv": chance}, dead, dead):
        watch.observe(stats)  # the healthy third update restarts the count: no warning yet
    with pytest.warns(RuntimeWarning, match="collapsed.*feature_spread"):
        watch.observe(dead)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for _ in range(5):
            watch.observe(dead)  # once only
        separating = CollapseWatch(updates=3)  # small features that D still tells apart
        for _ in range(5):
            separating.observe({"align/feature_std": 0.001, "align/feature_adv": 0.5})


def test_update_warns_when_f_has_collapsed() -> None:
    """Through `AlignmentNetworks.update`: F's output scaled to ~0 and D's to 0 (D's BCE on
    F's features exactly 2 ln 2) with a zero step size, so every round is collapsed; the
    same networks unscaled (features' std ≈ 0.1 at init) do not warn."""
    rng = np.random.default_rng(4)
    e, a = _batch(PENDULUM, 64, rng), _batch(CARTPOLE, 64, rng)
    ex, ag, keep = _rows(*e), _rows(*a), np.ones(64, dtype=bool)
    kw = {"lam": 1.0, "gumbel": None, "grad_penalty": 0.0, "max_grad_norm": None}
    runs = {}
    for collapsed in (False, True):
        nets = _nets(lr=0.0)
        if collapsed:
            with torch.no_grad():  # the output layers: F's trunk's and D's last Linear
                nets.feature.trunk[-1].weight.mul_(1e-4)
                nets.disc[-1].weight.zero_()
                nets.disc[-1].bias.zero_()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            for _ in range(nets.collapse.updates):
                stats = nets.update(ex, 0, ag, ag, keep, **kw)
        runs[collapsed] = ([str(w.message) for w in caught], stats)
    assert runs[False][0] == [] and runs[False][1]["align/feature_std"] > 0.05
    assert len(runs[True][0]) == 1 and "feature_spread" in runs[True][0][0]
    assert runs[True][1]["align/feature_adv"] == pytest.approx(2 * np.log(2), abs=1e-6)


def test_alignment_loss_falls_under_the_generator_step() -> None:
    nets = _nets()
    rng = np.random.default_rng(3)
    e = (*_batch(PENDULUM, 128, rng), 0)
    xp, rows = _batch(CARTPOLE, 128, rng)[0], torch.arange(128)
    f_before = [p.detach().clone() for p in nets.feature.parameters()]
    lf = [nets.generator_step(e, xp, rows, lam=100.0, gumbel=None)["align/L_F_generator"]]
    for _ in range(40):
        lf.append(nets.generator_step(e, xp, rows, lam=100.0, gumbel=None)["align/L_F_generator"])
    assert lf[-1] < 0.98 * lf[0]  # G moves the paired features toward f_E (F fixed: a
    assert lf[-1] <= min(lf[:10])  # few % on random states is all its actions can do)
    for p, q in zip(f_before, nets.feature.parameters(), strict=True):
        assert torch.equal(p, q)  # G's step leaves F alone


def test_gradients_reach_the_generator_through_the_discrete_relaxation() -> None:
    nets = _nets()
    rng = np.random.default_rng(4)
    f_e = nets.feature(*_batch(PENDULUM, 32, rng), 0).detach()
    gumbel = -torch.log(-torch.log(torch.rand(32, 2).clamp(1e-12, 1 - 1e-7)))
    l_f, _ = nets.alignment_loss(f_e, _batch(CARTPOLE, 32, rng)[0], gumbel)
    l_f.backward()
    grads = [p.grad for p in nets.generator.parameters()]
    assert all(g is not None for g in grads)
    assert sum(float(g.abs().sum()) for g in grads) > 0
    soft = nets.generator(f_e, gumbel)
    assert torch.all((soft > 0) & (soft < 1))  # relaxed, not a hard (gradient-less) one-hot


def test_time_aligned_pairing_across_horizons() -> None:
    t = np.array([0, 1, 100, 199])
    t_l, keep = aligned_steps(t, expert_horizon=200, learner_horizon=500, pairing="normalized")
    np.testing.assert_array_equal(t_l, [0, 2, 250, 497])
    assert keep.all()
    t_l, keep = aligned_steps(t, expert_horizon=200, learner_horizon=500, pairing="cut")
    np.testing.assert_array_equal(t_l, t)
    assert keep.all()
    t = np.array([0, 150, 300, 499])  # a longer expert (Acrobot 500) → Pendulum (200)
    t_l, keep = aligned_steps(t, expert_horizon=500, learner_horizon=200, pairing="normalized")
    np.testing.assert_array_equal(t_l, [0, 60, 120, 199])
    t_l, keep = aligned_steps(t, expert_horizon=500, learner_horizon=200, pairing="cut")
    np.testing.assert_array_equal(keep, [True, True, False, False])
    np.testing.assert_array_equal(t_l, [0, 150])
    with pytest.raises(ValueError, match="pairing must be one of"):
        aligned_steps(t, expert_horizon=500, learner_horizon=200, pairing="nearest")


def test_per_row_aligned_sampling_follows_t() -> None:
    buf = ReplayBuffer(300, 2, 1, seed=0)
    steps = np.concatenate([np.arange(100), np.arange(50), np.arange(150)])
    obs = np.stack([steps, np.arange(300)], 1).astype(np.float32)
    buf.add(obs, np.zeros((300, 1)), 0.0, obs, 0.0, episode=0, t=steps)
    want = np.array([5, 149, 0, 5, 120, 99, 200])  # 200: none stored, the nearest is 149
    s = sample_aligned_rows(buf, want)
    np.testing.assert_array_equal(s.t, [5, 149, 0, 5, 120, 99, 149])
    np.testing.assert_array_equal(s.obs[:, 0], s.t)  # the rows' own data comes along


def test_learned_reward_is_softplus_of_the_aligned_logits(demos) -> None:
    cfg = {**TINY, "normalize_reward": False, "absorbing": False}
    agent = DAILGAN("pendulum", demos["pendulum"], "cartpole", config=cfg)
    ro = agent._roll_out(0)
    logits = agent.alignment.logits(ro.flat("inputs"), ro.flat("actions"), 1)
    rew = agent._learned_reward(0, ro) - agent._gamma(0) * ro.truncated_value
    np.testing.assert_allclose(rew.reshape(-1), rewards.from_logits(logits, "gail"), rtol=1e-6)
    assert np.all(rew > 0)


@pytest.mark.parametrize(
    ("learner", "extra"),
    [("cartpole", {}), ("acrobot", {"inputs": "per_domain", "pairing": "cut", "learner": "ppo"})],
)
def test_tiny_runs_into_discrete_learner_domains(demos, learner, extra) -> None:
    agent = DAILGAN("pendulum", demos["pendulum"], learner, config={**TINY, **extra}, seed=0)
    d0 = [p.detach().clone() for p in agent.alignment.disc.parameters()]
    pi0 = [p.detach().clone() for p in agent.policy.actor_parameters()]
    stats = [agent._iterate(0, "train") for _ in range(4)]
    assert agent.env_steps == 4 * 2 * 64
    for s in stats:
        for k, v in s.items():
            assert np.isfinite(v), k
    assert stats[-1]["disc/loss"] < stats[0]["disc/loss"]  # D learns to tell the domains apart
    moved = [
        not torch.equal(a, b) for a, b in zip(d0, agent.alignment.disc.parameters(), strict=True)
    ]
    assert all(moved)
    assert any(
        not torch.equal(a, b) for a, b in zip(pi0, agent.policy.actor_parameters(), strict=True)
    )
    a, _ = agent.predict(np.zeros(agent.learner.obs_dim))
    assert 0 <= int(a) < agent.learner.act_dim


def test_discrete_expert_domain(demos) -> None:
    acro = collect_acrobot(2, 0)
    assert all(t.success for t in acro)
    agent = DAILGAN("acrobot", acro, "cartpole", config=TINY)
    assert agent.alignment.feature.input_layers[0].in_features == 6 + 3  # one-hot actions
    agent.train(128)
    assert agent.counters.phases["train"].env_steps == 128


def _state(agent: DAILGAN) -> dict[str, torch.Tensor]:
    out = {f"p.{k}": v.detach().clone() for k, v in agent.policy.state_dict().items()}
    out.update({f"a.{k}": v.detach().clone() for k, v in agent.alignment.state_dict().items()})
    return out


def test_checkpoint_resumes_bit_exactly(demos, tmp_path) -> None:
    straight = DAILGAN("pendulum", demos["pendulum"], "cartpole", config=TINY, seed=3)
    straight.train(128 * 4)
    resumed = DAILGAN("pendulum", demos["pendulum"], "cartpole", config=TINY, seed=3)
    resumed.train(128 * 2)
    resumed.save(tmp_path / "d.pt")
    resumed = DAILGAN.load(tmp_path / "d.pt")
    assert resumed.expert.ref.name == "pendulum" and resumed.learner.ref.name == "cartpole"
    resumed.train(128 * 4)
    a, b = _state(straight), _state(resumed)
    assert a.keys() == b.keys()
    for k in a:
        assert torch.equal(a[k], b[k]), k
    assert straight.counters.phases["train"].env_steps == resumed.env_steps == 512
    obs = np.random.default_rng(0).standard_normal((16, 4)).astype(np.float32)
    np.testing.assert_array_equal(straight.predict(obs)[0], resumed.predict(obs)[0])


def test_bad_input_is_refused_before_work(demos, tmp_path) -> None:
    with pytest.raises(ValueError, match="same task with the same physics"):
        DAILGAN("pendulum", demos["pendulum"], {"name": "pendulum", "physics": None})
    with pytest.raises(ValueError, match="lam must be >= 0"):
        DAILGAN("pendulum", demos["pendulum"], "cartpole", config={"lam": -0.1})
    with pytest.raises(ValueError, match="lam must be >= 0"):
        DAILGANConfig(lam=-1.0)
    with pytest.raises(ValueError, match="demonstrations"):
        DAILGAN("pendulum", demos["cartpole"], "cartpole")  # CartPole demos as Pendulum's
    with pytest.raises(TypeError, match="expert_demos must be"):
        DAILGAN("pendulum", None, "cartpole")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="pairing must be one of"):
        DAILGANConfig(pairing="nearest")
    with pytest.raises(ValueError, match="selection must be one of"):
        DAILGANConfig(selection="demo_loss")  # no learner-domain demonstrations
    with pytest.raises(ValueError, match="ppo_bc_weight is a term of the PPO loss"):
        DAILGANConfig(ppo_bc_weight=1.0, learner="trpo")
    with pytest.raises(ValueError, match="needs the same spaces"):  # Box(3) vs CartPole's
        anchor = {"ppo_bc_weight": 1.0, "learner": "ppo"}
        DAILGAN("pendulum", demos["pendulum"], "cartpole", config=anchor)
    gail = GAIL("cartpole", demos["cartpole"], config=TINY, seed=0, verbose=0)
    gail.save(tmp_path / "gail.pt")
    with pytest.raises(ValueError, match=r"GAIL|DAIL-GAN"):
        DAILGAN.load(tmp_path / "gail.pt")
    dail = DAILGAN("pendulum", demos["pendulum"], "cartpole", config=TINY)
    dail.save(tmp_path / "dail.pt")
    with pytest.raises(ValueError, match=r"DAIL-GAN|GAIL"):
        GAIL.load(tmp_path / "dail.pt")


@pytest.mark.slow
def test_pendulum_to_cartpole_reaches_the_goal_and_beats_its_control() -> None:
    """Issue 12's Pendulum → CartPole goal (≥ 450 over 20 deterministic episodes) at 100k
    learner steps with the defaults (ours: absorbing states), while the untrained-D control
    (`disc_updates: 0`, same seed) stays far below: the discriminator, not the reward's
    sign, makes the difference (docs/agents.md, "Absorbing states")."""
    from dtail.eval import evaluate

    demos = collect("pendulum", 20, 1000)
    agent = DAILGAN("pendulum", demos, "cartpole", config={"eval_every": 0}, seed=0)
    agent.train(100_000)
    res = evaluate(agent, "cartpole", n_episodes=20, seed=123456)
    assert res.mean_return >= 450
    control = DAILGAN(
        "pendulum", demos, "cartpole", config={"eval_every": 0, "disc_updates": 0}, seed=0
    )
    control.train(100_000)
    assert evaluate(control, "cartpole", n_episodes=20, seed=123456).mean_return < 100


def test_bc_anchor_clones_the_expert_domain_demos_in_the_learner_domain(tmp_path) -> None:
    """`ppo_bc_weight > 0` (same spaces only): the anchor holds the expert demonstrations
    encoded as learner rows, pulls π_L towards their actions (a larger weight: a smaller
    action error on them after the same training) and resumes bit-exactly."""
    from dtail.experts import collect_demos, scripted_expert

    wo = collect_demos(scripted_expert("window-open"), "window-open", n=1, seed=0, progress=False)
    cfg = {**TINY, "learner": "ppo", "n_steps": 32, "lr": 1e-3}
    errors = {}
    for w in (0.0, 50.0):
        agent = DAILGAN("window-open", wo, "window-close", config={**cfg, "ppo_bc_weight": w})
        if w:
            assert agent.anchor is not None and len(agent.anchor) == wo.n_transitions
            d = agent.anchor.sample(8)
            assert d.obs.shape == (8, 39) and d.act.shape == (8, 4)
        else:
            assert agent.anchor is None
        agent.train(64 * 6)
        traj = wo[0]
        pred = agent.predict(traj.obs[:-1], deterministic=True)[0]
        errors[w] = float(np.mean((pred - np.clip(traj.acts, -1, 1)) ** 2))
    assert errors[50.0] < 0.8 * errors[0.0], errors  # measured 0.35 vs 0.55
    pre = DAILGAN(
        "window-open",
        wo,
        "window-close",
        config={**cfg, "ppo_bc_weight": 5.0, "anchor_pretrain_epochs": 30},
    )
    before = pre.predict(wo[0].obs[:-1], deterministic=True)[0]
    pre.train(64)  # pre-trains once, then one iteration
    assert pre.bc_pretrained
    pred = pre.predict(wo[0].obs[:-1], deterministic=True)[0]
    after = float(np.mean((pred - np.clip(wo[0].acts, -1, 1)) ** 2))
    assert after < 0.5 * float(np.mean((before - np.clip(wo[0].acts, -1, 1)) ** 2)), after
    pre.save(tmp_path / "p.pt")
    assert DAILGAN.load(tmp_path / "p.pt").bc_pretrained  # not pre-trained twice
    with pytest.raises(ValueError, match="set ppo_bc_weight > 0"):
        DAILGANConfig(anchor_pretrain_epochs=5)
    with pytest.raises(ValueError, match="anchor_pretrain_lr_schedule"):
        DAILGANConfig(anchor_pretrain_lr_schedule="cosine")
    lin = DAILGAN(
        "window-open",
        wo,
        "window-close",
        config={
            **cfg,
            "ppo_bc_weight": 5.0,
            "anchor_pretrain_epochs": 30,
            "anchor_pretrain_lr_schedule": "linear",
        },
    )
    lin._pretrain_bc(0)
    lin_pred = lin.predict(wo[0].obs[:-1], deterministic=True)[0]
    lin_err = float(np.mean((lin_pred - np.clip(wo[0].acts, -1, 1)) ** 2))
    assert lin.bc_pretrained and lin_err < 0.75 * float(  # measured 0.34 vs 0.60
        np.mean((before - np.clip(wo[0].acts, -1, 1)) ** 2)
    )
    straight = DAILGAN("window-open", wo, "window-close", config={**cfg, "ppo_bc_weight": 5.0})
    straight.train(64 * 2)
    resumed = DAILGAN("window-open", wo, "window-close", config={**cfg, "ppo_bc_weight": 5.0})
    resumed.train(64)
    resumed.save(tmp_path / "a.pt")
    resumed = DAILGAN.load(tmp_path / "a.pt")
    resumed.train(64 * 2)
    a, b = _state(straight), _state(resumed)
    for k in a:
        assert torch.equal(a[k], b[k]), k


def test_learner_obs_norm_expert_reads_learner_states_like_the_demonstrations(
    demos, tmp_path
) -> None:
    """`learner_obs_norm: expert` (same spaces only): π_L's states are normalized by the
    expert demonstrations' statistics — the same raw state encodes the same in both domains —
    where the default normalizes them by the learner space's bounds; kept through save/load."""
    from dtail.experts import collect_demos, scripted_expert

    wo = collect_demos(scripted_expert("window-open"), "window-open", n=1, seed=0, progress=False)
    raw = wo[0].obs[:5]
    cfg = {**TINY, "learner": "ppo", "n_steps": 32}
    bounds = DAILGAN("window-open", wo, "window-close", config=cfg)
    agent = DAILGAN("window-open", wo, "window-close", config={**cfg, "learner_obs_norm": "expert"})
    np.testing.assert_array_equal(agent.tasks.encode(raw, 0), agent.expert_tasks.encode(raw, 0))
    assert not np.allclose(bounds.tasks.encode(raw, 0), bounds.expert_tasks.encode(raw, 0))
    agent.train(32)
    agent.save(tmp_path / "n.pt")
    loaded = DAILGAN.load(tmp_path / "n.pt")
    np.testing.assert_array_equal(loaded.tasks.encode(raw, 0), agent.tasks.encode(raw, 0))
    with pytest.raises(ValueError, match="learner_obs_norm must be one of"):
        DAILGANConfig(learner_obs_norm="demos")
    with pytest.raises(ValueError, match=r"learner_obs_norm: expert .*needs the same spaces"):
        DAILGAN("pendulum", demos["pendulum"], "cartpole", config={"learner_obs_norm": "expert"})


def test_feature_probe_script_reads_a_saved_agent(demos, tmp_path, capsys) -> None:
    """benchmarks/feature_probe.py: its fresh classifier separates separable rows and not
    identical ones, it probes a saved DAIL-GAN (spaces that differ: F's features only), and
    it refuses another agent's checkpoint by name."""
    mod = load_script("feature_probe")
    g = torch.Generator().manual_seed(0)
    x, y = torch.randn(1000, 3, generator=g), torch.randn(1000, 3, generator=g)
    assert mod.fresh_accuracy(x + 2.0, y, steps=300) > 0.9
    assert 0.4 < mod.fresh_accuracy(x, y, steps=300) < 0.6
    agent = DAILGAN("pendulum", demos["pendulum"], "cartpole", config=TINY, seed=0)
    agent.train(128 * 2)
    agent.save(tmp_path / "d.pt")
    run_main(mod, str(tmp_path / "d.pt"), "--rows", "256")
    out = capsys.readouterr().out.splitlines()
    assert out[1].startswith("  the run's D: accuracy") and "learner" in out[1]
    assert out[2].startswith("  F's per-feature std")
    assert "spaces differ" in out[3] and out[4].startswith("  a fresh D on F's features")
    assert len(out) == 5
    GAIL("cartpole", demos["cartpole"], config=TINY, seed=0, verbose=0).save(tmp_path / "g.pt")
    with pytest.raises(SystemExit, match="a GAIL checkpoint, not a DAIL-GAN one"):
        run_main(mod, str(tmp_path / "g.pt"))
