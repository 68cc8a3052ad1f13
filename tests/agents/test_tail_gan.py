"""TAIL-GAN: shapes, the sign of each loss term in the agent's own update, tiny runs of both
variants (ours and literal) Pendulum → CartPole (continuous), the reward's two parts,
bit-exact resume and bad input."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from benchmark_scripts import load_script, run_main
from controllers import collect

from dtail import rewards
from dtail.agents import GAIL, TAILGAN, TAILGANConfig

TINY = dict(
    n_envs=2,
    n_steps=64,
    batch_size=64,
    disc_batch_size=64,
    eval_every=0,
    trpo_cg_iters=5,
    trpo_critic_epochs=2,
)
S, T = "pendulum", "cartpole-continuous"


@pytest.fixture(scope="module")
def demos():
    return {S: collect(S, 3, 0), T: collect(T, 2, 0)}


def _agent(demos, seed: int = 0, **cfg) -> TAILGAN:
    return TAILGAN(S, demos[S], T, demos[T], config={**TINY, **cfg}, seed=seed)


def test_networks_tasks_and_predict(demos) -> None:
    agent = _agent(demos)
    assert [s.ref.name for s in agent.tasks] == [S, T]
    assert agent.source.buffer is not None and agent.target.buffer is not None
    assert agent.max_obs == 4 and agent.max_act == 1
    assert agent.alignment.feature.input_layers[0].in_features == 4 + 1
    assert agent.alignment.learner == 1 and agent.alignment.generator.spec.act_dim == 1
    assert len(agent.discriminators.state_dict()["discriminators"]) == 2  # D_T is task 1's
    obs = np.random.default_rng(0).standard_normal((5, 4)).astype(np.float32)
    a = agent.predict(obs)[0]
    assert a.shape == (5, 1)
    for task in (1, T, {"name": T, "physics": None}):
        np.testing.assert_array_equal(agent.predict(obs, task=task)[0], a)
    with pytest.raises(ValueError, match="must have 3 values"):
        agent.predict(obs, task=0)  # task 0 is the source (Pendulum: 3 values)


@pytest.mark.parametrize("lam", [0.0, 1.0])
def test_loss_terms_move_the_right_way_in_the_agents_update(demos, lam) -> None:
    agent = _agent(demos, disc_updates=0, disc_lr=3e-3, lam=lam)
    ro = agent._roll_out(1)  # fills the target replay; disc_updates 0: nothing trained
    src, tgt = agent.source, agent.target
    e = src.buffer.sample(256)
    r = agent._replays[1].sample(256)
    xs, as_ = e.obs[:, : src.obs_dim], e.act[:, : src.act_dim]
    xt, at = r.obs[:, : tgt.obs_dim], r.act[:, : tgt.act_dim]

    def align_accuracy() -> float:
        ls, lt = agent.alignment.logits(xs, as_, 0), agent.alignment.logits(xt, at, 1)
        return float(((ls > 0).mean() + (lt < 0).mean()) / 2)

    def target_accuracy() -> float:
        d = agent.discriminators
        demo = agent.target.buffer.sample(256)
        le = d.reward(d.inputs(demo.obs, demo.act, 1), 1, "airl")
        la = d.reward(d.inputs(r.obs, r.act, 1), 1, "airl")
        return float(((le > 0).mean() + (la < 0).mean()) / 2)

    acc0, tacc0 = align_accuracy(), target_accuracy()
    agent.config.disc_updates = 40
    first = agent._update_discriminator(1, ro)
    for _ in range(3):
        last = agent._update_discriminator(1, ro)
    if lam == 0:  # D separates S from T features (with λ > 0, F also shrinks L_F)
        assert align_accuracy() > max(acc0, 0.9)
    else:
        assert last["align/L_F"] < first["align/L_F"]  # F pulls the paired features together
        assert last["align/L_F_generator"] < first["align/L_F_generator"]  # and G does
    assert target_accuracy() > max(tacc0, 0.75)  # D_T: target demos from target rollouts
    assert last["target_disc/loss"] < first["target_disc/loss"]


def test_reward_combines_the_two_parts(demos) -> None:
    agent = _agent(demos, normalize_reward=False, target_weight=0.25, absorbing=False)
    ro = agent._roll_out(1)
    x, a = ro.flat("inputs"), ro.flat("actions")
    r_align = rewards.from_logits(agent.alignment.logits(x[:, :4], a[:, :1], 1), "gail")
    d = agent.discriminators
    r_t = d.reward(d.inputs(x, a, 1), 1, "gail")
    assert not np.allclose(r_align, r_t)
    rew = agent._learned_reward(1, ro) - agent._gamma(1) * ro.truncated_value
    np.testing.assert_allclose(rew.reshape(-1), 0.75 * r_align + 0.25 * r_t, rtol=1e-5)
    literal = _agent(demos, normalize_reward=False, target_weight=0.0, absorbing=False)
    ro = literal._roll_out(1)
    x, a = ro.flat("inputs"), ro.flat("actions")
    r_align = rewards.from_logits(literal.alignment.logits(x[:, :4], a[:, :1], 1), "gail")
    rew = literal._learned_reward(1, ro) - literal._gamma(1) * ro.truncated_value
    np.testing.assert_allclose(rew.reshape(-1), r_align, rtol=1e-6)


@pytest.mark.parametrize(
    "extra", [{}, {"target_weight": 0.0, "pairing": "cut", "normalize_reward": False}]
)
def test_both_variants_train_and_move(demos, extra) -> None:
    agent = _agent(demos, **extra)
    d0 = [p.detach().clone() for p in agent.alignment.disc.parameters()]
    dt0 = [p.detach().clone() for p in agent.discriminators[1].parameters()]
    pi0 = [p.detach().clone() for p in agent.policy.actor_parameters()]
    stats = [agent._iterate(1, "train") for _ in range(4)]
    assert agent.counters.phases["train"].env_steps == 4 * 2 * 64
    assert agent.counters.phases["train"].task_iterations == [0, 4]
    for s in stats:
        for k, v in s.items():
            assert np.isfinite(v), k
    assert stats[-1]["disc/loss"] < stats[0]["disc/loss"]  # D tells S from T apart
    assert all(
        not torch.equal(a, b) for a, b in zip(d0, agent.alignment.disc.parameters(), strict=True)
    )
    dt_moved = any(
        not torch.equal(a, b)
        for a, b in zip(dt0, agent.discriminators[1].parameters(), strict=True)
    )
    assert dt_moved == (agent.config.target_weight > 0)  # literal: D_T never trained
    assert ("target_disc/loss" in stats[-1]) == (agent.config.target_weight > 0)
    assert any(
        not torch.equal(a, b) for a, b in zip(pi0, agent.policy.actor_parameters(), strict=True)
    )


def _state(agent: TAILGAN) -> dict[str, torch.Tensor]:
    out = {f"p.{k}": v.detach().clone() for k, v in agent.policy.state_dict().items()}
    out.update({f"a.{k}": v.detach().clone() for k, v in agent.alignment.state_dict().items()})
    for i, p in enumerate(agent.discriminators[1].parameters()):
        out[f"d.{i}"] = p.detach().clone()
    return out


def test_checkpoint_resumes_bit_exactly(demos, tmp_path) -> None:
    straight = _agent(demos, seed=3)
    straight.train(128 * 4)
    resumed = _agent(demos, seed=3)
    resumed.train(128 * 2)
    resumed.save(tmp_path / "t.pt")
    resumed = TAILGAN.load(tmp_path / "t.pt", config=TAILGANConfig.from_dict(TINY))
    assert resumed.source.ref.name == S and resumed.target.ref.name == T
    resumed.train(128 * 4)
    a, b = _state(straight), _state(resumed)
    assert a.keys() == b.keys()
    for k in a:
        assert torch.equal(a[k], b[k]), k
    assert straight.counters.phases["train"].env_steps == resumed.env_steps == 512
    obs = np.random.default_rng(0).standard_normal((16, 4)).astype(np.float32)
    np.testing.assert_array_equal(straight.predict(obs)[0], resumed.predict(obs)[0])
    with pytest.raises(ValueError, match="another configuration"):
        TAILGAN.load(tmp_path / "t.pt", config={**TINY, "lam": 2.0})


def test_bad_input_is_refused_before_work(demos, tmp_path) -> None:
    with pytest.raises(ValueError, match="same task with the same physics"):
        TAILGAN(S, demos[S], {"name": S, "physics": None}, demos[S])
    with pytest.raises(ValueError, match="lam must be >= 0"):
        TAILGAN(S, demos[S], T, demos[T], config={"lam": -0.1})
    with pytest.raises(ValueError, match="target_weight must lie in"):
        TAILGANConfig(target_weight=1.5)
    with pytest.raises(ValueError, match="demonstrations"):
        TAILGAN(S, demos[S], T, demos[S])  # Pendulum demos as CartPole's
    with pytest.raises(TypeError, match="target_demos must be"):
        TAILGAN(S, demos[S], T, None)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="selection must be one of"):
        TAILGANConfig(selection="best")
    gail = GAIL(T, demos[T], config=TINY, seed=0, verbose=0)
    gail.save(tmp_path / "gail.pt")
    with pytest.raises(ValueError, match=r"GAIL|TAIL-GAN"):
        TAILGAN.load(tmp_path / "gail.pt")
    tail = _agent(demos)
    tail.save(tmp_path / "tail.pt")
    with pytest.raises(ValueError, match=r"TAIL-GAN|GAIL"):
        GAIL.load(tmp_path / "tail.pt")


def test_presets_load_as_configs() -> None:
    from omegaconf import OmegaConf

    from dtail.cli import config_dir

    for name, beta in (("tail_gan", 0.5), ("tail_gan_literal", 0.0)):
        node = OmegaConf.to_container(OmegaConf.load(config_dir() / "agent" / f"{name}.yaml"))
        node.pop("defaults")
        assert TAILGANConfig.from_dict(node).target_weight == beta


def test_curves_and_demo_loss_selection_read_the_target_only(demos, monkeypatch) -> None:
    import dtail.agents.core.callbacks as callbacks

    seen: list[int] = []
    measure = callbacks.demo_action_error

    def spy(agent, c, rows=None):
        seen.append(c)
        return measure(agent, c, rows)

    monkeypatch.setattr(callbacks, "demo_action_error", spy)
    agent = _agent(demos, selection="demo_loss", eval_every=1, eval_episodes=1)
    agent.train(2 * 64 * 3)
    assert seen and set(seen) == {1}  # π never acts in the source task
    assert agent.history and {h["task"] for h in agent.history} == {T}
    assert agent.best is not None and agent.best["restored"]
    assert -agent.best["score"] == pytest.approx(measure(agent, 1), rel=1e-6)


def test_demo_states_selection_compares_target_episodes_with_the_target_demos(demos) -> None:
    """`selection: demo_states` with the real evaluation: the curve episodes' states are
    kept and scored against the target demonstrations only; the best score is restored."""
    agent = _agent(demos, selection="demo_states", eval_every=1, eval_episodes=2)
    agent.train(2 * 64 * 3)
    scored = [h for h in agent.history if "demo_state_distance" in h]
    assert len(scored) == 3 and {h["task"] for h in scored} == {T}
    assert all(h["demo_state_distance"] > 0 for h in scored)
    assert agent.best is not None and agent.best["restored"]
    assert -agent.best["score"] == pytest.approx(min(h["demo_state_distance"] for h in scored))


def test_reward_freeze_stops_every_reward_network_but_not_the_policy(demos) -> None:
    """`reward_freeze_at`: from that fraction of the phase on, F, G, D, D_T and the
    terminal counts stay as they were while π keeps learning; before it, all of them move."""
    agent = _agent(demos, reward_freeze_at=0.5, absorbing=True)
    reward, policy, frozen = [], [], []

    def record(a: TAILGAN, stats: dict[str, float]) -> None:
        state = _state(a)
        reward.append({k: v for k, v in state.items() if not k.startswith("p.")})
        reward[-1]["counts"] = torch.tensor(a.terminal_counts.state()["learner"])
        policy.append({k: v for k, v in state.items() if k.startswith("p.")})
        frozen.append("disc/frozen" in stats)

    def moved(x: dict[str, torch.Tensor], y: dict[str, torch.Tensor]) -> bool:
        return any(not torch.equal(x[k], y[k]) for k in x)

    agent.train(128 * 4, callback=record)  # 4 iterations of 128 steps: 2 free, 2 frozen
    assert frozen == [False, False, True, True]
    assert moved(reward[0], reward[1])  # the reward's networks learn before the freeze
    assert not moved(reward[1], reward[2]) and not moved(reward[2], reward[3])
    assert moved(policy[1], policy[2]) and moved(policy[2], policy[3])  # π still learns
    with pytest.raises(ValueError, match="reward_freeze_at must lie in"):
        _agent(demos, reward_freeze_at=1.5)


def test_reward_parts_script_scores_demos_and_rollouts(demos, tmp_path, capsys) -> None:
    """benchmarks/tail_reward_parts.py: the β-mix of the two parts, on a saved checkpoint."""
    mod = load_script("tail_reward_parts")
    agent = _agent(demos, target_weight=0.25)
    agent.train(128 * 2)
    e = agent.target.buffer.sample(64)
    parts = mod.reward_parts(agent, e.obs, e.act)
    assert parts["mix"] == pytest.approx(0.75 * parts["r_align"] + 0.25 * parts["r_target"], 1e-5)
    agent.save(tmp_path / "t.pt")
    run_main(mod, str(tmp_path / "t.pt"), "--rollouts", "1")
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("target demonstrations") and "r_target" in out[0]
    assert out[1].startswith("policy rollout 0") and "success" in out[1]
