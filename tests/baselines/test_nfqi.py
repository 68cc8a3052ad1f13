"""NFQI (`dtail.baselines.NFQI`): the action discretization, the Bellman target (termination,
not truncation), learning discrete CartPole, predict in the env's space, save / load,
bit-exact resume and foreign checkpoints."""

from __future__ import annotations

import copy

import gymnasium as gym
import numpy as np
import pytest
import torch

from dtail.baselines import NFQI, NFQIConfig
from dtail.baselines._evaluation import evaluate_episodes
from dtail.baselines.nfqi import ActionGrid, bellman_targets, discretization_problem


@pytest.fixture(autouse=True)
def one_thread():
    """One torch thread (the small networks of these tests are slower on several)."""
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


TINY = {
    "q_hidden": [16],
    "epochs": 1,
    "max_updates": 4,
    "batch_size": 32,
    "warmup_episodes": 1,
    "episodes_per_iteration": 1,
}


def test_discrete_spaces_are_kept_and_box_spaces_discretized() -> None:
    d = ActionGrid(gym.spaces.Discrete(3))
    assert d.n == 3 and d.to_env(2) == 2 and d.nearest(1) == 1
    one = ActionGrid(gym.spaces.Box(-2.0, 2.0, (1,)), levels=5)
    assert one.kind == "grid" and one.n == 5
    np.testing.assert_allclose(one.actions[:, 0], [-2, -1, 0, 1, 2])
    two = ActionGrid(gym.spaces.Box(-1.0, 1.0, (2,)), levels=5)
    assert two.kind == "grid" and two.n == 25
    # Meta-World's Box(4): 5**4 > 64, so the axes set: the centre and ±0.5, ±1 per axis
    four = ActionGrid(gym.spaces.Box(-1.0, 1.0, (4,)), levels=5)
    assert four.kind == "axes" and four.n == 1 + 4 * 4 and four.actions.shape == (17, 4)
    assert (np.count_nonzero(four.actions, axis=1) <= 1).all()
    for grid in (one, two, four):
        for i in range(grid.n):
            a = grid.to_env(i)
            assert a.dtype == np.float32 and a.shape == grid.space.shape
            assert grid.space.contains(a) and grid.nearest(a) == i  # round trip


def test_spaces_nfqi_cannot_discretize_are_named() -> None:
    assert discretization_problem(gym.spaces.Box(-1.0, 1.0, (2,))) is None
    assert "infinite" in str(discretization_problem(gym.spaces.Box(-np.inf, np.inf, (2,))))
    assert "shape" in str(discretization_problem(gym.spaces.Box(-1.0, 1.0, (2, 2))))
    with pytest.raises(ValueError, match="cannot discretize"):
        ActionGrid(gym.spaces.Box(-np.inf, np.inf, (1,)))


def test_bad_config_is_refused_by_name() -> None:
    with pytest.raises(ValueError, match="gamma"):
        NFQIConfig(gamma=1.0)
    with pytest.raises(ValueError, match="action_levels"):
        NFQI("pendulum", config={"action_levels": 1})
    with pytest.raises(ValueError, match="unknown NFQI config keys"):
        NFQI("pendulum", config={"gama": 0.9})
    with pytest.raises(ValueError, match="optimizer must be one of"):
        NFQIConfig(optimizer="sgd")
    with pytest.raises(ValueError, match="q_init must be one of"):
        NFQIConfig(q_init="cold")


def test_the_bellman_target_stops_at_termination_not_truncation() -> None:
    q_next = torch.tensor([[1.0, 3.0], [1.0, 3.0]])
    y = bellman_targets(
        q_next,
        torch.tensor([1.0, 1.0]),
        torch.tensor([False, True]),
        gamma=0.5,
        reward_scale=2.0,
    )
    assert y.tolist() == [2.0 + 0.5 * 3.0, 2.0]
    # the dataset: a capped (truncated) CartPole episode is not terminated; Pendulum's
    # 200-step time limit never is
    m = NFQI("cartpole", config={**TINY, "max_episode_steps": 3}, seed=0)
    m.collect(4, epsilon=1.0)
    assert len(m.data) <= 12 and not m.data.terminated[2::3].any()
    p = NFQI("pendulum", config=TINY, seed=0)
    p.collect(1, epsilon=1.0)
    assert len(p.data) == 200 and not p.data.terminated.any()
    c = NFQI("cartpole", config=TINY, seed=0)
    c.collect(1, epsilon=1.0)  # random CartPole falls well before 500 steps
    assert c.data.terminated[-1] and not c.data.terminated[:-1].any()


def test_predict_acts_in_the_env_space() -> None:
    m = NFQI("pendulum", config=TINY, seed=0).train(1)
    env = gym.make("Pendulum-v1")
    obs, _ = env.reset(seed=0)
    a, state = m.predict(obs)
    assert state is None and a.shape == (1,) and env.action_space.contains(a)
    batch, _ = m.predict(np.stack([obs, obs]))
    assert batch.shape == (2, 1)
    assert m.q_values(obs).shape == (5,) and m.q_values(np.stack([obs] * 3)).shape == (3, 5)
    c = NFQI("cartpole", config=TINY, seed=0)
    a, _ = c.predict(np.zeros(4, np.float32))
    assert isinstance(a, int) and a in (0, 1)
    with pytest.raises(ValueError, match="4 values"):
        c.q_values(np.zeros(3))


def _cartpole_return(m: NFQI) -> float:
    return evaluate_episodes(m, "cartpole", n_episodes=10, seed=1000).mean_return


def test_q_learning_moves_the_greedy_return_above_random() -> None:
    # a random CartPole policy lasts about 22 steps, the untrained greedy one (a constant
    # action) about 9.8; 20 short iterations already do better than random
    m = NFQI("cartpole", config={"max_updates": 200}, seed=0)
    assert _cartpole_return(m) < 15
    m.train(20)
    assert m.history[-1]["td_error"] < 10  # Q stays bounded (no divergence)
    assert _cartpole_return(m) > 30


def test_nfqi_learns_discrete_cartpole() -> None:
    # the known NFQ result: CartPole balanced (return ≥ 195) on a small budget (~20k steps),
    # by the Q that `selection: best_return` keeps (what the NFQI + TA-TL row uses; NFQI
    # learns from the true reward). The last Q oscillates: in a fresh install of 2026-12-17
    # (numpy 2.4.6, torch 2.15.0) it scored 121, a few iterations after training returns of 500.
    m = NFQI("cartpole", config={"selection": "best_return"}, seed=0).train(70)
    assert m.env_steps < 30_000
    assert _cartpole_return(m) >= 195


def _params(m: NFQI) -> list[torch.Tensor]:
    return [p.detach().clone() for p in m.q.parameters()]


def _full_batch_loss(m: NFQI, q_target: torch.nn.Module) -> float:
    """The Huber loss of m.q on every transition against the targets of `q_target`."""
    x, x_next = m._norm(m.data.obs), m._norm(m.data.next_obs)
    a = torch.as_tensor(m.data.act)
    with torch.no_grad():
        y = bellman_targets(
            q_target(x_next),
            torch.as_tensor(m.data.rew),
            torch.as_tensor(m.data.terminated),
            gamma=m.config.gamma,
        )
        return float(torch.nn.SmoothL1Loss()(m.q(x).gather(1, a[:, None])[:, 0], y))


def test_rprop_takes_one_full_batch_step_per_epoch_and_lowers_the_loss() -> None:
    """`optimizer: rprop`: `epochs` full-batch steps per fit (no `max_updates` cap), with
    step sizes adapted afresh in every fit; the loss on the fit's own targets falls."""
    m = NFQI("cartpole", config={**TINY, "optimizer": "rprop", "epochs": 30}, seed=0)
    m.collect(4, epsilon=1.0)
    m.fit()
    q_old = copy.deepcopy(m.q)
    before = _full_batch_loss(m, q_old)
    first = m.optimizer
    m.fit()
    assert isinstance(m.optimizer, torch.optim.Rprop) and m.optimizer is not first
    assert [st["step"] for st in m.optimizer.state.values()] == [30] * len(m.optimizer.state)
    assert _full_batch_loss(m, q_old) < 0.5 * before


def test_fresh_q_init_fits_new_weights_to_the_previous_qs_targets() -> None:
    """`q_init: fresh`: each fit starts from new random weights (a function of the seed and
    the iteration) and a new optimizer, while the targets come from the previous Q; the
    global torch generator is left as it was."""
    cfg = {**TINY, "q_init": "fresh", "epochs": 100, "max_updates": 200}
    m = NFQI("cartpole", config=cfg, seed=0)
    m.collect(4, epsilon=1.0)
    m.fit()
    m.iterations = 1
    q_old = copy.deepcopy(m.q)
    m._reinitialize_q()
    drawn = copy.deepcopy(m.q)
    m._reinitialize_q()
    assert all(torch.equal(a, b) for a, b in zip(drawn.parameters(), _params(m), strict=True))
    loss_at_draw = _full_batch_loss(m, q_old)
    m.q.load_state_dict(q_old.state_dict())
    first, torch_state = m.optimizer, torch.get_rng_state()
    m.fit()
    assert torch.equal(torch.get_rng_state(), torch_state)
    assert m.optimizer is not first
    assert m.optimizer.state_dict()["state"][0]["step"] == 200
    assert _full_batch_loss(m, q_old) < 0.5 * loss_at_draw
    # a warm fit of the same data from the same previous Q ends elsewhere
    warm = NFQI("cartpole", config={**cfg, "q_init": "warm"}, seed=0)
    warm.collect(4, epsilon=1.0)
    warm.fit()
    warm.iterations = 1
    warm.fit()
    assert not torch.equal(_params(warm)[0], _params(m)[0])


@pytest.mark.parametrize(
    ("optimizer", "q_init"), [("adam", "warm"), ("rprop", "warm"), ("adam", "fresh")]
)
def test_save_load_and_bit_exact_resume(tmp_path, optimizer, q_init) -> None:
    cfg = {**TINY, "optimizer": optimizer, "q_init": q_init}
    m = NFQI("cartpole", config=cfg, seed=3).train(3)
    path = m.save(tmp_path / "nfqi.pt")
    loaded = NFQI.load(path)
    assert loaded.iterations == 3 and loaded.history == m.history
    for a, b in zip(_params(m), _params(loaded), strict=True):
        assert torch.equal(a, b)
    obs = np.array([0.01, -0.02, 0.03, 0.0], np.float32)
    np.testing.assert_array_equal(m.q_values(obs), loaded.q_values(obs))
    loaded.train(2)
    straight = NFQI("cartpole", config=cfg, seed=3).train(5)
    for a, b in zip(_params(straight), _params(loaded), strict=True):
        assert torch.equal(a, b)
    np.testing.assert_array_equal(straight.data.obs, loaded.data.obs)
    assert straight.history == loaded.history and straight.env_steps == loaded.env_steps
    other_seed = NFQI("cartpole", config=cfg, seed=4).train(5)
    assert not torch.equal(_params(other_seed)[0], _params(straight)[0])


def test_a_checkpoint_of_another_type_is_a_named_error(tmp_path) -> None:
    from dtail.baselines import BC

    path = NFQI("cartpole", config=TINY, seed=0).train(1).save(tmp_path / "nfqi.pt")
    with pytest.raises(ValueError, match="NFQI checkpoint, not a BC one"):
        BC.load(path)
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match=r"junk\.pt"):
        NFQI.load(tmp_path / "junk.pt")


def test_best_return_selection_keeps_the_q_that_collected_the_best_episodes(tmp_path) -> None:
    cfg = {**TINY, "selection": "best_return", "epsilon_decay_iterations": 1}
    m = NFQI("cartpole", config=cfg, seed=0).train(6)
    # iteration 0 explores at ε = 1 (and has no Q of its own yet): never a candidate
    own = [(i, h["mean_return"]) for i, h in enumerate(m.history) if i >= 1]
    best = max(r for _, r in own)
    assert m.best is not None and m.best["return"] == best
    assert m.best["iteration"] == max(i for i, r in own if r == best)  # the latest on ties
    obs = np.array([0.01, -0.02, 0.03, 0.0], np.float32)
    kept = NFQI("cartpole", config=cfg, seed=0)
    kept.q.load_state_dict(m.best["q"])
    kept.obs_mean, kept.obs_std = m.obs_mean, m.obs_std
    np.testing.assert_array_equal(m.q_values(obs, policy=True), kept.q_values(obs))
    assert m.predict(obs)[0] == kept.greedy_index(obs)
    loaded = NFQI.load(m.save(tmp_path / "best.pt"))
    assert loaded.best is not None and loaded.best["iteration"] == m.best["iteration"]
    np.testing.assert_array_equal(loaded.q_values(obs, policy=True), m.q_values(obs, policy=True))
    with pytest.raises(ValueError, match="selection"):
        NFQIConfig(selection="oracle")
    assert NFQI("cartpole", config=TINY, seed=0).train(3).best is None  # "final": the last Q


def test_best_window_selection_ranks_by_a_moving_average(tmp_path) -> None:
    """``best_window``: the Q that collected the last of `selection_window` consecutive own
    iterations of highest mean return (the latest on ties); a window of 1 is
    ``best_return``; the window survives save / load mid-run."""
    cfg = {**TINY, "selection": "best_window", "selection_window": 3}
    cfg["epsilon_decay_iterations"] = 1
    m = NFQI("cartpole", config=cfg, seed=0).train(8)
    r = [h["mean_return"] for h in m.history]
    assert [h["own"] for h in m.history] == [0.0] + [1.0] * 7
    windows = {i: float(np.mean(r[i - 2 : i + 1])) for i in range(3, 8)}  # own from 1
    best = max(windows.values())
    assert m.best is not None and m.best["return"] == pytest.approx(best)
    assert m.best["iteration"] == max(i for i, w in windows.items() if w == pytest.approx(best))
    one = NFQI("cartpole", config={**cfg, "selection_window": 1}, seed=0).train(8)
    ret = NFQI("cartpole", config={**cfg, "selection": "best_return"}, seed=0).train(8)
    assert one.best is not None and ret.best is not None
    assert (one.best["iteration"], one.best["return"]) == (
        ret.best["iteration"],
        ret.best["return"],
    )
    half = NFQI.load(NFQI("cartpole", config=cfg, seed=0).train(4).save(tmp_path / "h.pt"))
    half.train(4)
    assert half.best is not None and half.best["iteration"] == m.best["iteration"]
    with pytest.raises(ValueError, match="selection_window"):
        NFQIConfig(selection_window=0)
