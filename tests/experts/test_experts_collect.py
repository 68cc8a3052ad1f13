"""collect_demos semantics: shapes, metadata, seeds, filtering, errors, physics."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ConstantExpert, RandomExpert

from dtail.data import Demonstrations, Domain, load_demos, save_demos
from dtail.envs import is_success, make_env
from dtail.experts import collect_demos, collect_with_stats, evaluate_expert, expert_kind


def _random(name: str, seed: int = 0) -> RandomExpert:
    return RandomExpert(make_env(name).action_space, seed=seed)


def test_shapes_and_metadata_discrete() -> None:
    demos = collect_demos(
        _random("cartpole"), "cartpole", n=3, seed=7, only_successful=False, progress=False
    )
    assert isinstance(demos, Demonstrations) and len(demos) == 3
    assert demos.expert == "random" and demos.seed == 7 and demos.task == "cartpole"
    assert demos.domain == Domain()
    spec = demos.env_spec
    assert spec["env_id"] == "cartpole" and spec["horizon"] == 500
    assert spec["obs_dim"] == 4 and spec["act_dim"] == 1 and spec["discrete"] is True
    assert spec["n_actions"] == 2 and spec["act_low"] is None
    for traj in demos:
        t = len(traj)
        assert traj.obs.shape == (t + 1, 4) and traj.obs.dtype == np.float32
        assert traj.acts.shape == (t,) and traj.acts.dtype == np.int64
        assert traj.rews.shape == (t,) and len(traj.infos) == t
        assert traj.terminal  # a random cartpole falls over long before 500 steps
        assert traj.infos[-1]["is_success"] is False and not traj.success
        assert traj.success == is_success("cartpole", traj)


def test_episode_seeds_are_seed_plus_i() -> None:
    demos = collect_demos(
        _random("pendulum"), "pendulum", n=3, seed=11, only_successful=False, progress=False
    )
    for i, traj in enumerate(demos):
        obs0, _ = make_env("pendulum").reset(seed=11 + i)
        np.testing.assert_array_equal(traj.obs[0], obs0.astype(np.float32))
    again = collect_demos(
        _random("pendulum"), "pendulum", n=3, seed=11, only_successful=False, progress=False
    )
    for a, b in zip(demos, again, strict=True):
        np.testing.assert_array_equal(a.obs, b.obs)
        np.testing.assert_array_equal(a.acts, b.acts)


def test_continuous_actions_and_bounds() -> None:
    demos = collect_demos(
        _random("pendulum"), "pendulum", n=1, seed=0, only_successful=False, progress=False
    )
    traj = demos[0]
    assert traj.acts.shape == (200, 1) and traj.acts.dtype == np.float32
    assert not traj.terminal and len(traj) == 200
    assert demos.env_spec["act_low"] == [-2.0] and demos.env_spec["act_high"] == [2.0]
    assert demos.env_spec["discrete"] is False and demos.env_spec["n_actions"] is None
    np.testing.assert_allclose(demos.returns[0], traj.rews.sum(dtype=np.float64), rtol=1e-6)


class _OneGood:
    """Balances the pole in its second episode only (counts episodes by ``episode_start``)."""

    kind = "one-good"

    def __init__(self) -> None:
        self.episode = -1

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        if episode_start is not None and episode_start[0]:
            self.episode += 1
        if self.episode == 1:
            return np.array([1 if obs[2] + 0.5 * obs[3] > 0 else 0]), None
        return np.array([0]), None


def test_max_attempts_error_says_how_many() -> None:
    bad = _random("cartpole")
    with pytest.raises(RuntimeError, match=r"only 0 of 2 attempted .*n=2.*max_attempts=3 \(stop"):
        collect_demos(bad, "cartpole", n=2, seed=0, max_attempts=3, progress=False)
    with pytest.raises(
        RuntimeError, match=r"of 4 attempted .*max_attempts=4; success rule of 'cartpole': not term"
    ):
        collect_demos(_OneGood(), "cartpole", n=2, seed=0, max_attempts=4, progress=False)


def test_only_successful_filters() -> None:
    # a bang-bang controller on the pole angle and angular velocity balances cartpole
    class PoleController:
        kind = "pd"

        def predict(self, obs, **kwargs):
            return np.array([1 if obs[2] + 0.5 * obs[3] > 0 else 0]), None

    demos, stats = collect_with_stats(PoleController(), "cartpole", n=2, seed=0, progress=False)
    assert all(t.success for t in demos) and len(demos) == 2
    assert stats.successes >= 2 and stats.kept == 2
    assert stats.attempts == len(stats.returns) == len(stats.episode_seconds)
    mixed = collect_demos(
        PoleController(), "cartpole", n=2, seed=0, only_successful=False, progress=False
    )
    assert len(mixed) == 2


@pytest.mark.parametrize("n", [0, -1])
def test_n_must_be_positive(n: int) -> None:
    with pytest.raises(ValueError, match="n must be >= 1"):
        collect_demos(_random("cartpole"), "cartpole", n=n, seed=0)


def test_bad_arguments() -> None:
    expert = _random("cartpole")
    with pytest.raises(ValueError, match="max_attempts must be >= 3"):
        collect_demos(expert, "cartpole", n=3, seed=0, max_attempts=2)
    with pytest.raises(ValueError, match="unknown env 'cartpol'"):
        collect_demos(expert, "cartpol", n=1, seed=0)
    with pytest.raises(TypeError, match="predict"):
        collect_demos(object(), "cartpole", n=1, seed=0)
    with pytest.raises(ValueError, match="MuJoCo"):
        collect_demos(expert, "cartpole", n=1, seed=0, physics={"body_mass": {"pole": 2.0}})


def test_physics_recorded_in_domain(tmp_path) -> None:
    zero = ConstantExpert(np.zeros(28, dtype=np.float32))
    variant = collect_demos(
        zero, "door-friction4", n=1, seed=0, only_successful=False, progress=False
    )
    assert variant.task == "door" and variant.env_spec["env_id"] == "door-friction4"
    assert variant.domain == Domain(
        "door-friction4", {"geom_friction": {"body:door": [4.0, 4.0, 4.0]}}
    )
    custom = collect_demos(
        zero,
        "door",
        n=1,
        seed=0,
        only_successful=False,
        progress=False,
        physics={"body_mass": {"latch": 5.0}},
    )
    assert custom.domain == Domain("custom", {"body_mass": {"latch": 5.0}})
    traj = custom[0]
    assert len(traj) == 200 and traj.obs.shape == (201, 39) and traj.acts.shape == (200, 28)
    assert all("success" in info for info in traj.infos)
    assert not traj.success and traj.success == is_success("door", traj)
    path = save_demos(custom, tmp_path / "door.npz")
    loaded = load_demos(path)
    assert loaded.domain == custom.domain and loaded.expert == expert_kind(zero)


def test_evaluate_expert_protocol() -> None:
    result = evaluate_expert(_random("cartpole"), "cartpole", n_episodes=4, seed=100)
    assert result["episodes"] == 4 and result["success_rate"] == 0.0 and result["seed"] == 100
    assert result["return_mean"] > 0 and result["return_std"] >= 0
