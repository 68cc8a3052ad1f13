"""DTAIL-GAN: networks, padding, one iteration, checkpoints that resume bit-exactly, the
schedule inside the loop, bad input."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch
from controllers import collect

from dtail.adaptation import Bernoulli, ForgettingCurve, Never
from dtail.agents import DTAILGAN, DTAILGANConfig
from dtail.agents.core.trust_region import PolicyTrustRegion

TINY = dict(
    n_envs=2,
    n_steps=32,
    n_epochs=2,
    batch_size=32,
    disc_batch_size=64,
    aux_batch_size=32,
    aux_steps=2,
    eval_every=0,
)

# DTAIL-GAN on TRPO (TAIL-GAN's learner), one generator per task, normalized learned reward
TRPO = dict(
    learner="trpo", trpo_cg_iters=5, trpo_critic_epochs=2, task_heads=True, normalize_reward=True
)


@pytest.fixture(scope="module")
def demos():
    return {
        "pendulum": collect("pendulum", 4, 0),
        "cartpole-continuous": collect("cartpole-continuous", 3, 100),
    }


def make(demos, **over):
    return DTAILGAN(
        "pendulum", demos["pendulum"], config=DTAILGANConfig(**{**TINY, **over}), seed=0, verbose=0
    )


def make_adapted(demos, **over):
    """`make`, trained one source iteration, then adapted one target iteration (no reviews)."""
    agent = make(demos, **over)
    agent.train(64)
    agent.adapt(
        "cartpole-continuous", demos["cartpole-continuous"], schedule=Never(), total_timesteps=64
    )
    return agent


def test_networks_and_shapes(demos) -> None:
    agent = make(demos)
    assert agent.embedding[-1].out_features == 64
    assert agent.generator[-1].out_features == 1
    assert agent.discriminators[0][0].in_features == 3 + 1  # state ⊕ action
    a, _ = agent.predict(np.zeros(3))
    assert a.shape == (1,) and -2 <= a[0] <= 2
    batch, _ = agent.predict(np.zeros((5, 3)))
    assert batch.shape == (5, 1)
    z = agent.embed(np.zeros((7, 3)))
    assert z.shape == (7, 64)
    action_only = make(demos, disc_input="action")
    assert action_only.discriminators[0][0].in_features == 1


def test_one_iteration_losses_are_finite(demos) -> None:
    agent = make(demos)
    stats = agent._iterate(0, "source")
    for k, v in stats.items():
        assert np.isfinite(v), k
    assert agent.counters.phases["source"].env_steps == 64
    assert 0.0 <= stats["disc/accuracy_expert"] <= 1.0
    assert stats["reward/mean_learned"] > 0  # softplus rewards


def test_padding_growth_keeps_the_source_policy(demos) -> None:
    agent = make(demos)
    agent.train(64)
    obs = np.random.default_rng(0).standard_normal((10, 3)).astype(np.float32)
    before = agent.predict(obs, task=0)[0]
    z_before = agent.embed(obs)
    agent._add_task("cartpole-continuous", demos["cartpole-continuous"])
    assert agent.max_obs == 4 and agent.max_act == 1
    np.testing.assert_allclose(agent.predict(obs, task=0)[0], before, atol=1e-5)
    np.testing.assert_allclose(agent.embed(obs, task=0), z_before, atol=1e-5)
    a, _ = agent.predict(np.zeros(4), task="cartpole-continuous")
    assert a.shape == (1,)


def _state(agent: DTAILGAN) -> dict[str, torch.Tensor]:
    out = {f"e.{k}": v for k, v in agent.embedding.state_dict().items()}
    out.update({f"g.{k}": v for k, v in agent.generator.state_dict().items()})
    out.update({f"c.{k}": v for k, v in agent.critic.state_dict().items()})
    for i, d in enumerate(agent.discriminators):
        out.update({f"d{i}.{k}": v for k, v in d.state_dict().items()})
    out["log_std"] = agent.log_std.detach()
    return out


@pytest.mark.parametrize(
    "over",
    [{}, {"distill_weight": 1.0, "task_heads": True, "ppo_bc_weight": 1.0}, TRPO],
    ids=["thesis", "distill+heads+bc", "trpo+heads"],
)
def test_checkpoint_resumes_bit_exactly(demos, tmp_path, over) -> None:
    straight = make(demos, **over)
    straight.train(64 * 4)
    straight.adapt(
        "cartpole-continuous",
        demos["cartpole-continuous"],
        schedule=Bernoulli(0.5, seed=1),
        total_timesteps=64 * 4,
    )
    resumed = make(demos, **over)
    resumed.train(64 * 2)
    resumed.save(tmp_path / "a.pt")
    resumed = DTAILGAN.load(tmp_path / "a.pt", verbose=0)
    resumed.train(64 * 4)
    resumed.adapt(
        "cartpole-continuous",
        demos["cartpole-continuous"],
        schedule=Bernoulli(0.5, seed=1),
        total_timesteps=64 * 2,
    )
    resumed.save(tmp_path / "b.pt")
    resumed = DTAILGAN.load(tmp_path / "b.pt", verbose=0)
    resumed.adapt(
        "cartpole-continuous",
        demos["cartpole-continuous"],
        schedule=Bernoulli(0.5, seed=1),
        total_timesteps=64 * 4,
    )
    a, b = _state(straight), _state(resumed)
    assert a.keys() == b.keys()
    for k in a:
        assert torch.equal(a[k], b[k]), k
    assert straight.schedule_state == resumed.schedule_state
    assert (
        straight.counters.phases["adapt"].task_iterations
        == resumed.counters.phases["adapt"].task_iterations
    )
    assert not list(tmp_path.glob("*.tmp"))


def test_schedule_decides_the_task_of_each_iteration(demos) -> None:
    agent = make(demos)
    agent.train(64)
    sched = Bernoulli(0.3, seed=5)
    agent.adapt(
        "cartpole-continuous", demos["cartpole-continuous"], schedule=sched, total_timesteps=64 * 16
    )
    phase = agent.counters.phases["adapt"]
    assert phase.iterations == 16
    assert phase.task_iterations[0] == sched.reviews  # source reviews = the schedule's reviews
    assert phase.task_iterations[1] == 16 - sched.reviews
    ref = Bernoulli(0.3, seed=5)
    assert sum(ref.step() for _ in range(16)) == sched.reviews


def test_forgetting_curve_and_never_in_the_loop(demos) -> None:
    for sched, expect in ((ForgettingCurve(1.0, 2.0, 0.5), None), (Never(), 0)):
        agent = make(demos)
        agent.train(64)
        agent.adapt(
            "cartpole-continuous",
            demos["cartpole-continuous"],
            schedule=sched,
            total_timesteps=64 * 8,
        )
        reviews = agent.counters.phases["adapt"].task_iterations[0]
        assert reviews == (sched.reviews if expect is None else expect)


def test_distillation_holds_the_source_actions(demos, tmp_path) -> None:
    # the same source agent adapted with and without the distillation term (`never`: no
    # reviews, so only the distillation can keep the source): its source actions on the
    # source demo states drift less with it, and the anchor survives a checkpoint
    def drift(weight: float) -> float:
        agent = make(demos, distill_weight=weight, lr=3e-3)
        agent.train(64 * 2)
        agent.adapt(
            "cartpole-continuous",
            demos["cartpole-continuous"],
            schedule=Never(),
            total_timesteps=64 * 8,
        )
        start = make(demos, lr=3e-3)
        start.train(64 * 2)
        start._add_task("cartpole-continuous", demos["cartpole-continuous"])
        obs = np.array(start.source.buffer.obs)
        a0 = start.policy.mean_actions(obs, 0)
        if weight == 0:
            assert agent.anchor is None
        else:
            assert agent.anchor is not None
            assert len(agent.anchor["obs"]) == len(obs) + 2 * 64  # demos + own two rollouts
            agent.save(tmp_path / "d.pt")
            loaded = DTAILGAN.load(tmp_path / "d.pt", verbose=0)
            np.testing.assert_array_equal(loaded.anchor["obs"], agent.anchor["obs"])
            torch.testing.assert_close(loaded._distill_loss(), agent._distill_loss())
        return float(np.mean((agent.policy.mean_actions(obs, 0)[:, :1] - a0[:, :1]) ** 2))

    free, held = drift(0.0), drift(10.0)
    assert held < 0.5 * free, (held, free)


def test_ppo_bc_term_pulls_the_actions_to_the_demos(demos) -> None:
    # the same agent trained with and without the BC term in its PPO minibatches: with it,
    # its mean actions on the demonstration states end closer to the demonstrated actions
    def bc_error(weight: float) -> float:
        agent = make(demos, ppo_bc_weight=weight, lr=3e-3, aux_steps=0)
        agent.train(64 * 4)
        d = agent.source.buffer
        pred = agent.policy.mean_actions(np.array(d.obs), 0)
        return float(np.mean((pred - np.array(d.act)) ** 2))

    free, cloned = bc_error(0.0), bc_error(10.0)
    assert cloned < 0.5 * free, (cloned, free)
    with pytest.raises(ValueError, match="ppo_bc_weight"):
        DTAILGANConfig(ppo_bc_weight=-1.0)


def test_task_heads(demos, tmp_path) -> None:
    agent = make(demos, task_heads=True)
    agent.train(64 * 2)
    src_head = {k: v.clone() for k, v in agent.generator.state_dict().items()}
    agent.adapt(
        "cartpole-continuous",
        demos["cartpole-continuous"],
        schedule=Never(),
        total_timesteps=64 * 4,
    )
    assert len(agent.generators) == 2 and agent.head(1) is agent.generators[1]
    for k, v in agent.generator.state_dict().items():  # target iterations train the target's G
        assert torch.equal(v, src_head[k]), k
    assert not torch.equal(agent.generators[1][0].weight, agent.generators[0][0].weight)
    agent.save(tmp_path / "h.pt")
    loaded = DTAILGAN.load(tmp_path / "h.pt", verbose=0)
    obs = np.zeros((3, 4), np.float32)
    np.testing.assert_array_equal(loaded.predict(obs, task=1)[0], agent.predict(obs, task=1)[0])


def test_trpo_trains_each_task_head_inside_its_trust_region(demos) -> None:
    agent = make(demos, **TRPO, trpo_max_kl=0.005)
    for _ in range(2):
        stats = agent._iterate(0, "source")
        assert 0.0 < stats["trpo/approx_kl"] <= 0.005 + 1e-6, stats["trpo/approx_kl"]
    agent.adapt(
        "cartpole-continuous",
        demos["cartpole-continuous"],
        schedule=Never(),
        total_timesteps=64,
    )
    start = {k: v.clone() for k, v in agent.generators[1].state_dict().items()}
    source_head = {k: v.clone() for k, v in agent.generators[0].state_dict().items()}
    stats = agent._iterate(1, "adapt")
    assert 0.0 < stats["trpo/approx_kl"] <= 0.005 + 1e-6, stats["trpo/approx_kl"]
    moved = [k for k, v in agent.generators[1].state_dict().items() if not torch.equal(v, start[k])]
    assert moved, "TRPO left the target's generator where it was"
    for k, v in agent.generators[0].state_dict().items():  # the source's G is not the target's
        assert torch.equal(v, source_head[k]), k


def test_adapt_trpo_bc_weight_spares_the_new_task_and_keeps_the_reviews(demos) -> None:
    """`adapt_trpo_bc_weight`: TRPO's demonstration term on the new task's iterations while
    adapting; the source phase and the reviews of the source keep `trpo_bc_weight`."""
    agent = make(demos, **TRPO, trpo_bc_weight=1.0, adapt_trpo_bc_weight=0.0)
    seen: list[tuple[int, str, bool]] = []
    original = agent._trpo_demo_objective

    def spy(c, phase):
        term = original(c, phase)
        seen.append((c, phase, term is not None))
        return term

    agent._trpo_demo_objective = spy
    agent.train(64)
    sched = Bernoulli(0.5, seed=3)
    agent.adapt(
        "cartpole-continuous", demos["cartpole-continuous"], schedule=sched, total_timesteps=64 * 8
    )
    assert seen[0] == (0, "source", True)
    adapt = seen[1:]
    assert len(adapt) == 8 and {c for c, _, _ in adapt} == {0, 1}, adapt
    assert all(on == (c == 0) for c, _, on in adapt), adapt  # reviews only
    unset = make_adapted(demos, **TRPO, trpo_bc_weight=1.0)
    assert unset._trpo_bc_weight(1, "adapt") == 1.0  # None: the new task keeps trpo_bc_weight
    assert agent._trpo_bc_weight(1, "adapt") == 0.0 and agent._trpo_bc_weight(0, "adapt") == 1.0


def test_adapt_log_std_init_sets_the_new_tasks_sigma(demos, tmp_path) -> None:
    """`adapt_log_std_init`: the task `adapt` adds starts there, the source keeps its own σ;
    None: the new task starts at `log_std_init`; a reloaded agent keeps the trained σ."""
    for over, expect in (({"adapt_log_std_init": -1.0}, -1.0), ({}, -2.0)):
        agent = make_adapted(demos, log_std_init=-2.0, lr=1e-5, **over)
        log_std = agent.log_std.detach()
        assert log_std[0, 0] == pytest.approx(-2.0, abs=0.01)
        assert log_std[1, 0] == pytest.approx(expect, abs=0.01), over
        agent.log_std.data[1] = -3.0  # as if trained there
        agent.save(tmp_path / "a.pt")
        assert torch.equal(DTAILGAN.load(tmp_path / "a.pt").log_std.detach(), agent.log_std.data)


def test_adapt_fresh_head_starts_the_new_task_from_a_new_generator(demos, tmp_path) -> None:
    """`adapt_fresh_head`: the task `adapt` adds gets a newly initialized G (small initial
    actions), not the copy of the source's G that `task_heads` gives; the source's G is
    untouched; the same seed gives the same head, and save / load keeps it."""
    over = dict(task_heads=True, lr=1e-6, n_epochs=1)

    def heads(**more):
        agent = make(demos, **over, **more)
        agent.train(64)
        source_g = [p.detach().clone() for p in agent.head(0).parameters()]
        agent.adapt(
            "cartpole-continuous",
            demos["cartpole-continuous"],
            schedule=Never(),
            total_timesteps=64,
        )
        for before, p in zip(source_g, agent.head(0).parameters(), strict=True):
            assert torch.equal(before, p)  # no reviews: the source's G stays as trained
        return agent

    copied, fresh, again = heads(), heads(adapt_fresh_head=True), heads(adapt_fresh_head=True)
    w0, w1 = (a.head(1)[0].weight.detach() for a in (copied, fresh))
    assert (w0 - copied.head(0)[0].weight.detach()).abs().max() < 1e-3  # a copy, barely moved
    assert (w1 - fresh.head(0)[0].weight.detach()).abs().max() > 0.05  # a new network
    for p, q in zip(fresh.head(1).parameters(), again.head(1).parameters(), strict=True):
        assert torch.equal(p, q)
    x = np.asarray(fresh.tasks[1].buffer.obs)  # the new task's demonstration states
    assert np.abs(fresh.policy.mean_actions(x, 1)).max() < 0.2  # small initial actions
    fresh.save(tmp_path / "f.pt")
    loaded = DTAILGAN.load(tmp_path / "f.pt")
    for p, q in zip(fresh.head(1).parameters(), loaded.head(1).parameters(), strict=True):
        assert torch.equal(p, q)
    with pytest.raises(ValueError, match=r"adapt_fresh_head.*task_heads"):
        DTAILGANConfig(adapt_fresh_head=True, task_heads=False)


def test_trpo_retention_bound_holds_the_source_policy(demos) -> None:
    """`trpo_retention_weight`: the target's TRPO steps are bounded by the source policy's
    KL on the source demonstration states as well, so the source's distribution there moves
    far less than without the bound (no reviews: `Never`); the logged retention KL stays
    within TRPO's bound, and a review's step has no such term."""
    over = dict(**{**TRPO, "task_heads": False}, trpo_max_kl=0.05, log_std_init=-1.0)

    def moved(weight: float) -> tuple[float, list[dict[str, float]]]:
        agent = make_adapted(demos, **over, trpo_retention_weight=weight)
        x = torch.as_tensor(agent.source.buffer.obs)
        mask = agent.tasks.masks[0]
        with torch.no_grad():
            before = agent.policy.distribution(x, 0, mask)
        stats = [agent._iterate(1, "adapt") for _ in range(4)]
        with torch.no_grad():
            after = agent.policy.distribution(x, 0, mask)
            kl = float(agent.policy.kl(before, after, mask).mean())
        assert agent._retention_kl(0, "adapt") is None  # reviews: no retention term
        return kl, stats

    free, free_stats = moved(0.0)
    held, held_stats = moved(10.0)
    assert all("trpo/retention_kl" not in st for st in free_stats)
    assert all(0.0 <= st["trpo/retention_kl"] <= 0.05 + 1e-6 for st in held_stats), held_stats
    assert free > 0 and held < 0.25 * free, (held, free)


def test_adapt_embedding_warmup_holds_e_then_lets_it_move(demos) -> None:
    """`adapt_embedding_warmup`: the new task's first TRPO steps move its own G only, so E
    on the source's states stays as trained (fresh head, no reviews, no auxiliary step)
    while the new head learns; after the warm-up's env steps E moves again; refused with
    PPO."""
    over = dict(**TRPO, adapt_fresh_head=True, trpo_max_kl=0.05, contrastive_weight=0.0)

    def e_moved(warmup: int, steps: int) -> tuple[float, DTAILGAN]:
        agent = make(demos, **over, adapt_embedding_warmup=warmup)
        agent.train(64)
        x = np.array(agent.source.buffer.obs[:, : agent.source.obs_dim])  # its demo states
        before = agent.embed(x, task=0)
        agent.adapt(
            "cartpole-continuous",
            demos["cartpole-continuous"],
            schedule=Never(),
            total_timesteps=steps,
        )
        return float(np.abs(agent.embed(x, task=0) - before).max()), agent

    held, agent = e_moved(10**6, 192)  # three iterations, all in the warm-up
    assert held < 1e-6, held
    untrained = copy.deepcopy(agent.policy)  # the new head as `adapt` made it
    untrained.reset_head(1, seed=agent.seed * 1000 + 1)
    w, w0 = agent.head(1)[-1].weight.detach(), untrained.head(1)[-1].weight.detach()
    assert float((w - w0).abs().max()) > 1e-4  # the new head learnt meanwhile
    free, _ = e_moved(0, 192)
    late, _ = e_moved(64, 192)  # the warm-up ends after the first iteration
    assert free > 1e-3 and late > 1e-3, (free, late)
    with pytest.raises(ValueError, match="adapt_embedding_warmup holds TRPO's step"):
        DTAILGANConfig(adapt_embedding_warmup=1000)  # learner ppo


def test_trpo_rehearsal_holds_the_source_demonstrations(demos) -> None:
    """`trpo_rehearsal_weight`: the new task's TRPO steps also ascend the source's
    demonstration log-likelihood, so it stays higher than without the term (shared G, no
    reviews: `Never`); a review gets no such term; refused with PPO."""
    over = dict(**{**TRPO, "task_heads": False}, trpo_max_kl=0.05, log_std_init=-1.0)

    def source_loglik(weight: float) -> float:
        agent = make_adapted(demos, **over, trpo_rehearsal_weight=weight)
        for _ in range(4):
            agent._iterate(1, "adapt")
        x = torch.as_tensor(agent.source.buffer.obs)
        act = torch.as_tensor(agent.source.buffer.act)
        mask = agent.tasks.masks[0]
        assert agent._trpo_demo_objective(0, "adapt") is None  # reviews: no rehearsal
        with torch.no_grad():
            return float(
                agent.policy.log_prob(agent.policy.distribution(x, 0, mask), act, mask).mean()
            )

    free, held = source_loglik(0.0), source_loglik(10.0)
    assert held > free + 0.1, (held, free)
    with pytest.raises(ValueError, match="trpo_rehearsal_weight"):
        DTAILGANConfig(trpo_rehearsal_weight=1.0)  # learner ppo


def test_aux_trust_region_bounds_the_auxiliary_steps_kl(demos) -> None:
    """`aux_max_kl` scales the contrastive step back until the policy's KL on the rollout's
    states is within it; unbounded, the same step moves the policy further."""
    bound = 1e-6
    over = dict(lr=3e-3, contrastive_weight=1.0, aux_steps=4)
    free, held = make(demos, **over), make(demos, **over, aux_max_kl=bound)
    for _ in range(2):
        f, h = free._iterate(0, "source"), held._iterate(0, "source")
    assert f["aux/step_fraction"] == 1.0 and f["aux/kl_demos"] > 10 * bound, f
    assert h["aux/step_fraction"] < 1.0, h
    assert h["aux/kl_rollout"] <= bound and h["aux/kl_demos"] <= bound, h


def test_embedding_cosine_reads_a_collapse(demos) -> None:
    """`aux/embedding_cos`: the mean pairwise cosine of E on the demonstration states, 1
    when E maps every state onto one ray; logged with and without the auxiliary step."""
    agent = make(demos)
    slot = agent.tasks[0]
    with torch.no_grad():
        u = torch.nn.functional.normalize(
            agent.embedding(torch.as_tensor(np.array(slot.buffer.obs))), dim=1
        )
        cos = u @ u.T
        n = len(u)
        pairwise = float((cos.sum() - cos.diagonal().sum()) / (n * (n - 1)))
    assert agent.embedding_cosine(0) == pytest.approx(pairwise, abs=1e-5)
    assert pairwise < 0.99
    with torch.no_grad():  # E's last layer outputs its bias alone: one ray
        agent.embedding[-1].weight.zero_()
        agent.embedding[-1].bias.fill_(0.5)
    assert agent.embedding_cosine(0) == pytest.approx(1.0, abs=1e-5)
    assert "aux/embedding_cos" in make(demos, contrastive_weight=0.0)._iterate(0, "source")


def test_trust_region_line_search(demos) -> None:
    """The line search keeps the longest halved step within the bound (its KL recomputed
    independently), and undoes a step no halving brings within it."""
    agent = make(demos)
    policy, mask = agent.policy, agent.tasks.masks[0]
    x = agent.tasks[0].buffer.sample(128).obs
    params = [*agent.embedding.parameters(), *agent.generators.parameters()]
    start = [p.detach().clone() for p in params]
    gen = torch.Generator().manual_seed(0)

    def kick() -> None:
        with torch.no_grad():
            for p in params:
                p.add_(0.05 * torch.randn(p.shape, generator=gen))

    region = PolicyTrustRegion(policy, 0, mask, [x[:64], x], params)
    kick()
    full = max(region.kls())
    (kl_part, kl), fraction = region.bound(full / 10)
    assert kl_part <= full / 10
    assert 0.0 < fraction < 1.0 and 0.0 < kl <= full / 10
    xt = torch.as_tensor(x)
    with torch.no_grad():
        before = [p.detach().clone() for p in params]
        for p, p0 in zip(params, start, strict=True):
            p.copy_(p0)
        d0 = policy.distribution(xt, 0, mask)
        for p, p1 in zip(params, before, strict=True):
            p.copy_(p1)
        d1 = policy.distribution(xt, 0, mask)
        assert float(policy.kl(d0, d1, mask).mean()) == pytest.approx(kl, rel=1e-5)

    region = PolicyTrustRegion(policy, 0, mask, [x], params)
    kick()
    assert region.bound(0.0) == ([0.0], 0.0)
    assert all(torch.equal(p, p0) for p, p0 in zip(params, before, strict=True))


def test_bad_input(demos, tmp_path) -> None:
    with pytest.raises(ValueError, match=r"obs \(T\+1, 4\).*obs \(T\+1, 3\)"):
        DTAILGAN("pendulum", demos["cartpole-continuous"], config=DTAILGANConfig(**TINY), seed=0)
    with pytest.raises(ValueError, match="1-D Box action"):
        DTAILGAN("cartpole", demos["pendulum"], seed=0)
    with pytest.raises(ValueError, match="target_gamma"):
        DTAILGANConfig(target_gamma=1.5)
    with pytest.raises(ValueError, match="aux_max_kl must be > 0"):
        make(demos, aux_max_kl=0.0)
    with pytest.raises(ValueError, match="adapt_trpo_bc_weight must be >= 0"):
        make(demos, **TRPO, adapt_trpo_bc_weight=-1.0)
    with pytest.raises(ValueError, match="adapt_trpo_bc_weight and trpo_rehearsal_weight are"):
        make(demos, adapt_trpo_bc_weight=0.5)  # PPO
    with pytest.raises(ValueError, match="trpo_retention_weight bounds TRPO's step"):
        make(demos, trpo_retention_weight=1.0)  # PPO
    with pytest.raises(ValueError, match="trpo_retention_weight must be >= 0"):
        make(demos, **TRPO, trpo_retention_weight=-1.0)
    with pytest.raises(ValueError, match="disc_input"):
        DTAILGANConfig(disc_input="pixels")
    with pytest.raises(ValueError, match="unknown DTAIL-GAN config keys"):
        DTAILGANConfig.from_dict({"learning_rate": 1})
    with pytest.raises(ValueError, match="lam"):
        Bernoulli(1.2, seed=0)
    agent = make(demos)
    with pytest.raises(ValueError, match="total_timesteps"):
        agent.train(0)
    with pytest.raises(ValueError, match="unknown task"):
        agent.predict(np.zeros(3), task="acrobot")
    with pytest.raises(ValueError, match="3 values"):
        agent.predict(np.zeros(5))
    agent.save(tmp_path / "a.pt")
    with pytest.raises(ValueError, match="another configuration"):
        DTAILGAN.load(tmp_path / "a.pt", config=DTAILGANConfig(**{**TINY, "lr": 0.5}))
    with pytest.raises(FileNotFoundError):
        DTAILGAN.load(tmp_path / "missing.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="not a readable"):
        DTAILGAN.load(tmp_path / "junk.pt")
