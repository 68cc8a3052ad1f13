"""Continual adaptation (issue 15 §1): the metrics on a synthetic history, review selection
by estimated retention, growth that keeps earlier tasks' outputs bit-identical, a tiny
three-task DTAIL-GAN run that resumes bit-exactly, and BC + experience replay."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from controllers import collect

from dtail.adaptation import Bernoulli, LowestRetention, Never, UniformReview, make_selector
from dtail.agents import DTAILGAN, DTAILGANConfig
from dtail.agents.dtail_gan import adapt_phase
from dtail.baselines import BC, BCER
from dtail.eval.continual import (
    accuracy_matrix,
    average_final_success,
    bwt,
    continual_metrics,
    fwt_gem,
    fwt_libero,
    nbt_libero,
    plot_accuracy_matrices,
)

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
STEPS = 64  # env steps of one TINY iteration


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    """One torch thread: the machine's cores are shared (and tiny networks gain nothing)."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture(scope="module")
def demos():
    from dtail.experts import collect_demos, scripted_expert

    return {
        "pendulum": collect("pendulum", 3, 0),
        "cartpole-continuous": collect("cartpole-continuous", 2, 100),
        **{
            name: collect_demos(scripted_expert(name), name, n=1, seed=0, progress=False)
            for name in ("window-open", "window-close")
        },
    }


TASKS = ("pendulum", "cartpole-continuous", "window-open")


def make(demos, **over) -> DTAILGAN:
    return DTAILGAN(
        "pendulum", demos["pendulum"], config=DTAILGANConfig(**{**TINY, **over}), seed=0, verbose=0
    )


# -- metrics ----------------------------------------------------------------------------


def test_metrics_on_a_synthetic_history(tmp_path) -> None:
    # three tasks; row i: after learning task i; task i+1 measured zero-shot
    r = accuracy_matrix([[0.9, 0.1], [0.7, 1.0, 0.2], [0.5, 0.8, 0.6]], 3)
    assert np.isnan(r[0, 2])
    assert average_final_success(r) == pytest.approx((0.5 + 0.8 + 0.6) / 3)
    assert bwt(r) == pytest.approx(((0.5 - 0.9) + (0.8 - 1.0)) / 2)
    b = [0.0, 0.05, 0.1]
    assert fwt_gem(r, b) == pytest.approx(((0.1 - 0.05) + (0.2 - 0.1)) / 2)
    assert fwt_libero(r) == pytest.approx((0.9 + 1.0 + 0.6) / 3)  # one checkpoint per task
    assert fwt_libero(r, [[0.5, 0.9], [], [0.2, 0.4, 0.6]]) == pytest.approx((0.7 + 1.0 + 0.4) / 3)
    # NBT: task 0 drops 0.2 then 0.4 (mean 0.3), task 1 drops 0.2
    assert nbt_libero(r) == pytest.approx((0.3 + 0.2) / 2)
    m = continual_metrics(r, b)
    assert m["accuracy_matrix"][0][2] is None and m["bwt"] == pytest.approx(bwt(r))
    assert m["fwt_gem"] == pytest.approx(fwt_gem(r, b))
    # a metric that needs an unmeasured cell is None, not an error
    gap = accuracy_matrix([[0.9], [0.7, 1.0], [0.5, 0.8, 0.6]], 3)
    assert continual_metrics(gap, b)["fwt_gem"] is None
    with pytest.raises(ValueError, match="NaN"):
        fwt_gem(gap, b)
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        accuracy_matrix([[1.5]])
    with pytest.raises(ValueError, match="N×N"):
        bwt(np.zeros((2, 3)))
    png = plot_accuracy_matrices({"a": r, "b": r}, ["t0", "t1", "t2"], tmp_path / "m.png")
    assert png.stat().st_size > 1000


# -- review selection -------------------------------------------------------------------


def test_lowest_retention_reviews_the_task_forgotten_most() -> None:
    sel = LowestRetention(threshold=0.5, epsilon=0.01, min_interval=1)
    errors = np.array([0.02, 0.05, 0.01])
    assert sel.choose(3, lambda: errors) is None  # first sight: the best errors
    assert sel.best == [0.02, 0.05, 0.01]
    # task 1's error ×3 (R = 0.06 / 0.16 = 0.375), task 0's ×2 (R = 0.03 / 0.05 = 0.6)
    errors = np.array([0.04, 0.15, 0.01])
    assert sel.choose(3, lambda: errors) == 1
    np.testing.assert_allclose(sel.last_retention, [0.6, 0.375, 1.0])
    errors = np.array([0.10, 0.05, 0.01])  # task 1 restored, task 0 now lowest
    assert sel.choose(3, lambda: errors) == 0
    assert sel.reviews_per_task == [1, 1]
    # an error below the best lowers the best; retention stays in (0, 1]
    errors = np.array([0.001, 0.05, 0.01])
    assert sel.choose(3, lambda: errors) is None and sel.best[0] == 0.001
    # min_interval: at most one review every k iterations
    spaced = LowestRetention(threshold=0.9, min_interval=3)
    spaced.choose(1, lambda: np.array([0.01]))
    picks = [spaced.choose(1, lambda: np.array([1.0])) for _ in range(9)]
    assert picks == [0, None, None, 0, None, None, 0, None, None]
    # the state restores the exact future decisions
    copy = LowestRetention()
    copy.load_state_dict(sel.state_dict())
    nxt = np.array([0.5, 0.5, 0.5])
    assert copy.choose(3, lambda: nxt) == sel.choose(3, lambda: nxt)
    assert copy.state_dict() == sel.state_dict()
    # carry_over: a new phase's selector starts from the previous one's best errors
    carried = LowestRetention(carry_over=True)
    carried.inherit(sel.state_dict())
    assert carried.best == sel.best
    fresh = LowestRetention()
    fresh.inherit(sel.state_dict())
    assert fresh.best == []
    with pytest.raises(ValueError, match="threshold"):
        LowestRetention(threshold=0.0)
    with pytest.raises(ValueError, match="2 values for 3"):
        sel.choose(3, lambda: np.zeros(2))


def test_uniform_review_is_the_two_task_schedule_with_one_earlier_task() -> None:
    ref, sel = Bernoulli(0.3, seed=4), UniformReview(Bernoulli(0.3, seed=4), seed=9)
    got = [sel.choose(1, lambda: np.zeros(1)) for _ in range(200)]
    assert got == [0 if ref.step() else None for _ in range(200)]
    # with four earlier tasks: every one reviewed, about λ of the iterations, seeded
    sel = make_selector("bernoulli", seed=3, lam=0.5)
    picks = [sel.choose(4, lambda: np.zeros(4)) for _ in range(2000)]
    counts = np.bincount([p for p in picks if p is not None], minlength=4)
    assert 0.45 < counts.sum() / 2000 < 0.55 and counts.min() > 180
    assert sel.reviews_per_task == counts.tolist()
    again = make_selector("bernoulli", seed=3, lam=0.5)
    assert [again.choose(4, lambda: np.zeros(4)) for _ in range(2000)] == picks
    never = make_selector("never")
    assert all(never.choose(3, lambda: np.zeros(3)) is None for _ in range(50))
    with pytest.raises(ValueError, match="unknown review selector"):
        make_selector("sometimes")


# -- the agent --------------------------------------------------------------------------


def _actions_and_log_probs(agent: DTAILGAN, c: int, obs: np.ndarray):
    x = agent._encode(obs, c)
    mean = agent.policy.mean_actions(x, c)  # the Rust forward (rollouts, evaluation)
    with torch.no_grad():
        xt = torch.from_numpy(x)
        dist = agent.policy.distribution(xt, c, agent.tasks.masks[c])
        lp = agent.policy.log_prob(dist, torch.from_numpy(mean), agent.tasks.masks[c])
    return torch.from_numpy(mean[:, : agent.tasks[c].act_dim].copy()), dist[0], lp


@pytest.mark.parametrize("heads", [True, False], ids=["task_heads", "shared_head"])
def test_growth_keeps_earlier_outputs_bit_identical(demos, heads) -> None:
    # pendulum (3 / 1) → cartpole-continuous (4 / 1) → window-open (39 / 4): the padded sizes
    # grow; → window-close (39 / 4): they do not. The actions the agent acts with (the Rust
    # forward: rollouts, evaluation, predict) are bit-identical after every growth; the
    # torch forward (PPO's log-probabilities) is bit-identical where the sizes stay and
    # within float32 rounding where they grow (BLAS sums a longer, zero-padded row).
    agent = make(demos, task_heads=heads)
    agent.train(STEPS * 2)
    rng = np.random.default_rng(0)
    names = (*TASKS[1:], "window-close")
    for k, name in enumerate(names, start=1):
        probes = {
            c: rng.standard_normal((16, agent.tasks[c].obs_dim)).astype(np.float32)
            for c in range(k)
        }
        sizes = (agent.max_obs, agent.max_act)
        before = {c: _actions_and_log_probs(agent, c, o) for c, o in probes.items()}
        agent._add_task(name, demos[name])
        grew = sizes != (agent.max_obs, agent.max_act)
        assert grew == (name != "window-close")
        for c, o in probes.items():
            after = _actions_and_log_probs(agent, c, o)
            act = agent.tasks[c].act_dim
            assert torch.equal(before[c][0], after[0]), (name, c)  # the Rust forward
            for b, a in zip(before[c][1:], after[1:], strict=True):
                a = a[:, :act] if a.ndim == 2 else a
                b = b[:, :act] if b.ndim == 2 else b
                if grew:
                    torch.testing.assert_close(a, b, rtol=0, atol=1e-6)
                else:
                    assert torch.equal(b, a), (name, c)
        if heads:  # the new head is a copy of the latest one
            for p, q in zip(
                agent.generators[k].parameters(), agent.generators[k - 1].parameters(), strict=True
            ):
                assert torch.equal(p, q)
        agent.adapt(name, demos[name], schedule=Never(), total_timesteps=STEPS)  # move on
    assert agent.max_obs == 39 and agent.max_act == 4


def test_three_task_run_reviews_earlier_tasks_and_resumes_bit_exactly(demos, tmp_path) -> None:
    over = {"distill_weight": 1.0, "task_heads": True, "ppo_bc_weight": 1.0}

    def run(stop_at: int | None) -> DTAILGAN:
        a = make(demos, **over)
        a.train(STEPS * 2)
        a.adapt(
            TASKS[1], demos[TASKS[1]], schedule=Bernoulli(0.5, seed=1), total_timesteps=STEPS * 3
        )
        sel = LowestRetention(threshold=0.99, epsilon=1e-6, min_interval=1)
        if stop_at is None:
            a.adapt(TASKS[2], demos[TASKS[2]], schedule=sel, total_timesteps=STEPS * 6)
            return a
        a.adapt(TASKS[2], demos[TASKS[2]], schedule=sel, total_timesteps=STEPS * stop_at)
        a.save(tmp_path / "mid.pt")
        b = DTAILGAN.load(tmp_path / "mid.pt", verbose=0)
        b.adapt(
            TASKS[2],
            demos[TASKS[2]],
            schedule=LowestRetention(threshold=0.99, epsilon=1e-6, min_interval=1),
            total_timesteps=STEPS * 6,
        )
        return b

    straight = run(None)
    p1, p2 = straight.counters.phases["adapt"], straight.counters.phases[adapt_phase(2)]
    assert p1.iterations == 3 and p2.iterations == 6 and len(p2.task_iterations) == 3
    sel_state = straight.schedule_state
    assert sel_state["kind"] == "lowest_retention"
    reviews = p2.task_iterations[:2]
    assert sum(reviews) > 0  # a strict threshold: some review happens
    assert reviews == (sel_state["reviews"] + [0, 0])[:2]
    assert p2.task_iterations[2] == 6 - sum(reviews)
    assert straight.reviews_per_phase()["adapt2"] == reviews
    # the anchor holds every earlier task: the source's states and task 1's
    assert [e[0] for e in straight._anchor_entries()] == [0, 1]
    errors = straight.demo_errors()
    assert errors.shape == (3,) and np.all(errors >= 0)
    resumed = run(2)
    for (k, v), (k2, v2) in zip(
        straight.policy.state_dict().items(), resumed.policy.state_dict().items(), strict=True
    ):
        assert k == k2 and torch.equal(v, v2), k
    for d, d2 in zip(straight.discriminators, resumed.discriminators, strict=True):
        for v, v2 in zip(d.state_dict().values(), d2.state_dict().values(), strict=True):
            assert torch.equal(v, v2)
    assert resumed.schedule_state == straight.schedule_state
    for name in TASKS:  # every task still acts
        a, _ = straight.predict(np.zeros(straight.tasks[TASKS.index(name)].obs_dim), task=name)
        assert np.all(np.isfinite(a))


def test_retention_carries_over_to_the_next_phase(demos, tmp_path) -> None:
    agent = make(demos)
    agent.train(STEPS)
    sel = lambda: LowestRetention(threshold=0.9, carry_over=True)  # noqa: E731
    agent.adapt(TASKS[1], demos[TASKS[1]], schedule=sel(), total_timesteps=STEPS * 2)
    first = agent.schedule_state
    agent.adapt(TASKS[2], demos[TASKS[2]], schedule=sel(), total_timesteps=STEPS * 2)
    assert agent.schedule_history["adapt"] == first
    best = agent.schedule_state["best"]
    assert len(best) == 2 and best[0] <= first["best"][0]  # the lowest since task 0 was learned
    agent.save(tmp_path / "c.pt")
    assert DTAILGAN.load(tmp_path / "c.pt", verbose=0).schedule_history == agent.schedule_history


def test_adapt_refuses_what_it_cannot_continue(demos) -> None:
    agent = make(demos)
    agent.train(STEPS)
    agent.adapt(TASKS[1], demos[TASKS[1]], schedule=Never(), total_timesteps=STEPS)
    agent.adapt(TASKS[2], demos[TASKS[2]], schedule=Never(), total_timesteps=STEPS)
    with pytest.raises(ValueError, match="learned in an earlier phase"):
        agent.adapt(TASKS[1], demos[TASKS[1]], schedule=Never(), total_timesteps=STEPS)
    with pytest.raises(ValueError, match="source"):
        agent.adapt("pendulum", demos["pendulum"], schedule=Never(), total_timesteps=STEPS)
    with pytest.raises(TypeError, match="review selector"):
        agent.adapt(TASKS[2], demos[TASKS[2]], schedule="never", total_timesteps=STEPS)
    # a bool schedule with several earlier tasks: uniform choice, seeded from the agent
    agent.adapt(TASKS[2], demos[TASKS[2]], schedule=Never(), total_timesteps=STEPS * 2)
    assert agent.schedule_state["kind"] == "uniform_review"
    fresh = make(demos)
    fresh.train(STEPS)
    fresh.adapt(TASKS[1], demos[TASKS[1]], schedule=Never(), total_timesteps=STEPS)
    fresh._add_task(TASKS[2], demos[TASKS[2]])  # added but never learned
    with pytest.raises(ValueError, match="has not been learned"):
        fresh.adapt("window-close", demos[TASKS[2]], schedule=Never(), total_timesteps=STEPS)


# -- BC + experience replay -------------------------------------------------------------


def test_bc_er_forgets_less_than_bc_fine_tuning(demos) -> None:
    cfg = {"task_heads": True, "batch_size": 64}
    er = BCER("pendulum", demos["pendulum"], config=cfg, seed=0, memory_demos=2)
    er.learn("pendulum", None, epochs=30)
    ft = BC("pendulum", demos["pendulum"], config=cfg, seed=0).train(30, tasks=[0])
    assert er.loss(0) == pytest.approx(ft.loss(0))  # the same first task
    learned = er.loss(0)
    er.learn("cartpole-continuous", demos["cartpole-continuous"], epochs=30)
    ft.finetune("cartpole-continuous", demos["cartpole-continuous"], epochs=30)
    assert er.replayed > 0
    assert er.loss(0) < ft.loss(0), (er.loss(0), ft.loss(0), learned)
    assert er.loss(1) < 0.5  # the new task is learned too
    assert er.epochs == [30, 30]
    # only the first memory_demos demonstrations of an earlier task are replayed
    ((c, x, _),) = er._memory(1)
    assert c == 0 and len(x) == sum(len(t) for t in demos["pendulum"][:2])
    with pytest.raises(ValueError, match="memory_demos"):
        BCER("pendulum", demos["pendulum"], seed=0, memory_demos=0)
