"""NFQI + TA-TL (`dtail.baselines.NFQITATL`): the unpaired state alignment on a toy pair with
a known map, the apprentice acting in the target, the stages' order, save / load, bit-exact
resume, foreign checkpoints, Meta-World's Box(4) and the pairs it refuses."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from dtail.baselines import NFQI, NFQITATL, TATLConfig
from dtail.baselines.manifold_alignment import (
    alignment_maps,
    local_geometry_similarity,
    manifold_alignment,
)
from dtail.baselines.ta_tl import (
    StateAlignment,
    fit_alignment,
    fit_manifold_alignment,
    tatl_problem,
)

NFQ_TINY = {
    "q_hidden": [16],
    "epochs": 1,
    "max_updates": 4,
    "batch_size": 32,
    "warmup_episodes": 1,
    "episodes_per_iteration": 1,
}
TINY = {
    "source": {**NFQ_TINY, "max_episode_steps": 30},
    "target": NFQ_TINY,
    "mapping_episodes": 2,
    "mapping_steps": 20,
    "mapping_batch": 32,
    "mapping_restarts": 2,
    "model_hidden": [16],
    "model_updates": 10,
    "model_refit_updates": 3,
    "guide_iterations": 2,
}


@pytest.fixture(autouse=True)
def one_thread():
    """One torch thread (the small matrices of these tests are slower on several)."""
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


def _toy_pair(n: int = 1500) -> tuple[np.ndarray, ...]:
    """Source transitions of a linear system with skewed, anisotropic states; target states
    are A·source states, in another order (unpaired)."""
    rng = np.random.default_rng(0)
    s = np.stack(
        [rng.gamma(2.0, 1.0, n), rng.uniform(-1, 3, n), rng.normal(0, 0.3, n) ** 2 - 0.5], 1
    ).astype(np.float32)
    m = np.array([[0.9, 0.1, 0.0], [0.0, 0.8, 0.2], [0.1, 0.0, 0.7]], np.float32)
    a = np.array([[1.0, 0.5, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, -1.0], [0.5, -1.0, 0.3]], np.float32)
    s2 = s @ m.T
    order = rng.permutation(n)
    return s, s2, s[order] @ a.T, s2[order] @ a.T, a


def test_the_alignment_lowers_its_objective_towards_the_known_maps() -> None:
    s, s2, t, t2, a = _toy_pair()
    torch.manual_seed(0)
    al = StateAlignment(3, 4)
    curve = fit_alignment(
        al, (s, s2), (t, t2), steps=300, lr=1e-2, batch=64, cycle_weight=1.0,
        rng=np.random.default_rng(0), restarts=3,
    )  # fmt: skip
    assert curve[-1] < curve[0] / 20
    # the true maps, written in the alignment's standardized coordinates, score near 0
    true = StateAlignment(3, 4)
    true.load_state_dict(al.state_dict())
    ms, ss = al.norm_s.mean.numpy(), al.norm_s.std.numpy()
    mt, st = al.norm_t.mean.numpy(), al.norm_t.std.numpy()
    inv = np.linalg.pinv(a)
    with torch.no_grad():
        true.chi_net[0].weight.copy_(torch.as_tensor(inv * st[None, :] / ss[:, None]))
        true.chi_net[0].bias.copy_(torch.as_tensor((inv @ mt - ms) / ss))
        true.psi_net[0].weight.copy_(torch.as_tensor(a * ss[None, :] / st[:, None]))
        true.psi_net[0].bias.copy_(torch.as_tensor((a @ ms - mt) / st))
    np.testing.assert_allclose(true.chi(s @ a.T), s, atol=1e-3)
    ev = [torch.as_tensor(v[:256]) for v in (s, s2, t, t2)]
    with torch.no_grad():
        at_true = float(true.loss((ev[0], ev[1]), (ev[2], ev[3]), 1.0))
        fitted = float(al.loss((ev[0], ev[1]), (ev[2], ev[3]), 1.0))
    assert fitted == pytest.approx(curve[-1])
    assert at_true < curve[0] / 100 and fitted < 10 * at_true + 0.05
    # ψ is (close to) χ's inverse on the target states (the cycle term)
    back = al.psi(al.chi(t))
    assert np.abs(back - t).mean() < 0.2 * np.abs(t - t.mean(0)).mean()


def test_manifold_alignment_recovers_a_map_that_keeps_local_geometry() -> None:
    """The paper's mapping (`mapping_method: uma`): when the target states are the source
    states rotated, scaled and re-ordered, the map it learns is near the true one; with a
    constant extra target dimension the map stays finite (whitened coordinates)."""
    rng = np.random.default_rng(0)
    x = rng.standard_normal((300, 2)) * [1.0, 0.6]
    rot = np.array([[0.6, -0.8], [0.8, 0.6]]) * 2.0
    y = (x @ rot.T)[rng.permutation(300)]
    w = local_geometry_similarity(x, y, k=4)
    to_x, to_y = alignment_maps(*manifold_alignment(x, y, k=4))
    truth = np.linalg.inv(rot)
    assert np.linalg.norm(to_x - truth) < 0.3 * np.linalg.norm(truth)
    assert np.linalg.norm(to_y - rot) < 0.3 * np.linalg.norm(rot)
    assert w.shape == (300, 300) and (w > 0).sum(1).min() >= 3  # each row keeps its matches
    y3 = np.concatenate([y, np.full((300, 1), 2.0)], 1)  # a dimension that never varies
    to_x3, _ = alignment_maps(*manifold_alignment(x, y3, k=4))
    assert to_x3.shape == (2, 3) and np.linalg.norm(to_x3[:, :2] - truth) < 0.3 * np.linalg.norm(
        truth
    )
    with pytest.raises(ValueError, match="more than k = 4 rows"):
        manifold_alignment(x[:4], y, k=4)
    with pytest.raises(ValueError, match="finite"):
        manifold_alignment(np.full((10, 2), np.nan), y, k=4)


def test_manifold_alignment_sets_the_linear_maps_of_the_stage() -> None:
    s, s2, t, t2, _ = _toy_pair(400)
    al = StateAlignment(3, 4)
    curve = fit_manifold_alignment(
        al, (s, s2), (t, t2), points=200, k=4, mu=1.0, cycle_weight=1.0,
        rng=np.random.default_rng(0),
    )  # fmt: skip
    assert len(curve) == 2 and curve[1] < curve[0]  # the same objective as the MMD fit's
    assert np.all(np.isfinite(al.chi(t))) and al.chi(t).shape == s.shape
    assert float(al.chi_net[0].bias.detach().abs().sum()) == 0.0
    with pytest.raises(ValueError, match="linear maps"):
        fit_manifold_alignment(
            StateAlignment(3, 4, (8,)), (s, s2), (t, t2), points=50, k=4, mu=1.0,
            cycle_weight=1.0, rng=np.random.default_rng(0),
        )  # fmt: skip
    m = NFQITATL(
        "pendulum", "cartpole-continuous", config={**TINY, "mapping_method": "uma"}, seed=0
    )
    m.train_source(1)
    m.fit_mapping()
    assert m.mapped and len(m.mapping_curve) == 2
    m.train_target(1)
    assert m.target_model.iterations == 1


def test_the_stages_run_in_order_and_the_apprentice_acts_in_the_target() -> None:
    m = NFQITATL("pendulum", "cartpole-continuous", config=TINY, seed=0)
    with pytest.raises(RuntimeError, match="train_source"):
        m.fit_mapping()
    m.train_source(1)
    with pytest.raises(RuntimeError, match="fit_mapping"):
        m.train_target(1)
    m.fit_mapping()
    assert m.mapped and m.mapping_curve[-1] < m.mapping_curve[0]
    assert m.env_steps["source"] > m.source_model.env_steps > 0
    assert len(m.target_model.data) == m.env_steps["target"] > 0  # its random episodes
    space = m.target_model.env.action_space
    obs = np.array([0.01, 0.0, -0.02, 0.1], np.float32)
    i = m.apprentice_index(obs)
    assert 0 <= i < m.target_model.grid.n
    a, _ = m.predict(obs)  # before train_target: the apprentice's action
    assert space.contains(a) and m.target_model.grid.nearest(a) == i
    batch, _ = m.predict(np.stack([obs, obs]))
    assert batch.shape == (2, 1)
    m.train_target(2)
    hist = m.target_model.history
    assert [h["guide_prob"] for h in hist] == [1.0, 0.5]
    assert len(m.model_losses["target"]) == 3  # first fit + one refit per iteration
    a, _ = m.predict(obs)  # now the target Q's greedy action
    assert space.contains(a) and m.target_model.grid.nearest(a) == m.target_model.greedy_index(obs)


def _params(m: NFQITATL) -> list[torch.Tensor]:
    nets = (m.source_model.q, m.target_model.q, m.alignment, m.f_source, m.f_target)
    return [p.detach().clone() for net in nets for p in net.state_dict().values()]


def test_save_load_and_bit_exact_resume(tmp_path) -> None:
    def fresh() -> NFQITATL:
        return NFQITATL("pendulum", "cartpole-continuous", config=TINY, seed=5)

    m = fresh().train_source(1)
    m.fit_mapping()
    m.train_target(1)
    loaded = NFQITATL.load(m.save(tmp_path / "tatl.pt"))
    for a, b in zip(_params(m), _params(loaded), strict=True):
        assert torch.equal(a, b)
    assert loaded.mapped and loaded.mapping_curve == m.mapping_curve
    assert loaded.env_steps == m.env_steps
    loaded.train_target(2)
    straight = fresh().train_source(1)
    straight.fit_mapping()
    straight.train_target(3)
    for a, b in zip(_params(straight), _params(loaded), strict=True):
        assert torch.equal(a, b)
    assert straight.target_model.history == loaded.target_model.history
    # a checkpoint saved between the stages resumes too
    resumed = NFQITATL.load(fresh().train_source(1).save(tmp_path / "mid.pt"))
    assert not resumed.mapped and resumed.source_model.iterations == 1
    resumed.fit_mapping()
    resumed.train_target(3)
    for a, b in zip(_params(straight), _params(resumed), strict=True):
        assert torch.equal(a, b)


def test_a_checkpoint_of_another_type_is_a_named_error(tmp_path) -> None:
    nfqi = NFQI("pendulum", config=NFQ_TINY, seed=0).train(1).save(tmp_path / "nfqi.pt")
    with pytest.raises(ValueError, match="NFQI checkpoint, not a NFQITATL one"):
        NFQITATL.load(nfqi)
    tatl = NFQITATL("pendulum", "cartpole-continuous", config=TINY, seed=0)
    path = tatl.save(tmp_path / "tatl.pt")
    with pytest.raises(ValueError, match="NFQITATL checkpoint, not a NFQI one"):
        NFQI.load(path)


def test_bad_settings_and_pairs_are_refused_by_name(monkeypatch) -> None:
    with pytest.raises(ValueError, match="gamma"):
        TATLConfig(source={"gamma": 2.0})
    with pytest.raises(ValueError, match="guide_end"):
        TATLConfig(guide_end=1.5)
    with pytest.raises(ValueError, match="mapping_method must be 'mmd' or 'uma'"):
        TATLConfig(mapping_method="procrustes")
    with pytest.raises(ValueError, match="mapping_hidden must be empty"):
        TATLConfig(mapping_method="uma", mapping_hidden=(8,))
    with pytest.raises(ValueError, match="uma_neighbours must be at most 7"):
        TATLConfig(mapping_method="uma", uma_neighbours=8)
    assert tatl_problem({"name": "pendulum"}, {"name": "cartpole-continuous"}) is None
    assert tatl_problem("window-open", "window-close") is None

    import gymnasium as gym

    import dtail.envs

    class _Info:
        observation_space = gym.spaces.Box(-1.0, 1.0, (3,))
        action_space = gym.spaces.Box(-np.inf, np.inf, (2,))

    class _Entry:
        def info(self) -> _Info:
            return _Info()

    monkeypatch.setattr(dtail.envs, "get_task", lambda name: _Entry())
    why = tatl_problem("pendulum", "unbounded")
    assert why is not None and "source" in why and "infinite" in why


def test_window_open_to_window_close_runs(tmp_path) -> None:
    # Meta-World's Box(4) is discretized into the axes set (17 actions); episodes capped
    cfg = {
        **TINY,
        "source": {**NFQ_TINY, "max_episode_steps": 10},
        "target": {**NFQ_TINY, "max_episode_steps": 10},
        "mapping_episodes": 1,
    }
    m = NFQITATL("window-open", "window-close", config=cfg, seed=0)
    assert m.source_model.grid.n == m.target_model.grid.n == 17
    m.train_source(1)
    m.fit_mapping()
    m.train_target(1)
    obs, _ = m.target_model.env.reset(seed=0)
    a, _ = m.predict(obs)
    assert a.shape == (4,) and m.target_model.env.action_space.contains(a)
    assert NFQITATL.load(m.save(tmp_path / "w.pt")).target_model.iterations == 1
