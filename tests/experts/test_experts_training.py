"""RL experts: tuned settings, training, saving / loading (VecNormalize included), errors."""

from __future__ import annotations

import numpy as np
import pytest

from dtail.experts import (
    collect_demos,
    evaluate_expert,
    load_expert,
    train_expert,
    training_settings,
    tuned_settings,
    vecnormalize_path,
)

#: Below the tuned 100k budget; reached 500 with seeds 0, 1, 2 at 50k and 70k steps (see
#: docs/experts.md for its measured seeds.
CARTPOLE_STEPS = 70_000


def test_cartpole_ppo_expert_is_perfect(tmp_path) -> None:
    model = train_expert(
        "cartpole",
        seed=0,
        total_timesteps=CARTPOLE_STEPS,
        progress_bar=False,
        save_path=tmp_path / "expert",
    )
    result = evaluate_expert(model, "cartpole", n_episodes=20, seed=10_000)
    assert result["success_rate"] == 1.0, result
    assert result["return_mean"] == 500.0
    loaded = load_expert(tmp_path / "expert.zip")
    assert loaded.dtail_task == "cartpole" and loaded.dtail_algo == "ppo"
    assert loaded.get_vec_normalize_env() is None
    obs = np.random.default_rng(0).normal(size=(16, 4)).astype(np.float32)
    np.testing.assert_array_equal(
        model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0]
    )


def test_vecnormalize_saved_loaded_and_applied(tmp_path) -> None:
    model = train_expert(
        "acrobot",
        seed=3,
        total_timesteps=512,
        progress_bar=False,
        hyperparams={"n_envs": 2, "n_steps": 128, "batch_size": 64},
        save_path=tmp_path / "acro.zip",
        tensorboard_log=tmp_path / "tb",
    )
    vn = model.get_vec_normalize_env()
    assert vn is not None and not vn.norm_reward  # tuned: norm_obs only
    assert vecnormalize_path(tmp_path / "acro.zip") == tmp_path / "acro_vecnormalize.pkl"
    assert (tmp_path / "acro_vecnormalize.pkl").is_file()
    assert any((tmp_path / "tb").rglob("events.out.tfevents.*"))
    loaded = load_expert(tmp_path / "acro")
    lvn = loaded.get_vec_normalize_env()
    assert lvn is not None and lvn.training is False
    np.testing.assert_array_equal(lvn.obs_rms.mean, vn.obs_rms.mean)
    # collect_demos feeds normalized observations and records raw ones
    demos = collect_demos(loaded, "acrobot", n=1, seed=5, only_successful=False, progress=False)
    traj = demos[0]
    expected = [
        int(loaded.predict(lvn.normalize_obs(o.astype(np.float64)), deterministic=True)[0])
        for o in traj.obs[:20]
    ]
    np.testing.assert_array_equal(traj.acts[:20], expected)
    assert np.abs(traj.obs).max() <= 4 * np.pi * 9 / 4 + 1e-3  # raw acrobot obs, not z-scores


def test_tuned_settings_lookup() -> None:
    s = tuned_settings("ppo", "cartpole")
    assert s.source == "tasks.cartpole" and s.n_envs == 8 and s.normalize is None
    assert s.total_timesteps == 100_000 and s.hyperparams["learning_rate"] == "lin_0.001"
    assert tuned_settings("ppo", "acrobot").normalize == {"norm_obs": True, "norm_reward": False}
    assert tuned_settings("ppo", "door-friction4").source == "default"
    assert tuned_settings("trpo", "pendulum").source == "tasks.pendulum"
    t = training_settings("pendulum", total_timesteps=10, hyperparams={"n_envs": 2, "gamma": 0.5})
    assert t.total_timesteps == 10 and t.n_envs == 2 and t.hyperparams["gamma"] == 0.5


def test_bad_input() -> None:
    with pytest.raises(ValueError, match="unknown algo 'dqn'"):
        train_expert("cartpole", algo="dqn", seed=0)
    with pytest.raises(ValueError, match="unknown env 'cartpol'"):
        train_expert("cartpol", seed=0)
    for budget in (0, -5):
        with pytest.raises(ValueError, match="total_timesteps must be > 0"):
            train_expert("cartpole", seed=0, total_timesteps=budget)
    with pytest.raises(ValueError, match="total_timesteps must be a positive int"):
        train_expert("cartpole", seed=0, total_timesteps=1.5)
    with pytest.raises(ValueError, match="Box action space"):
        train_expert("cartpole", algo="sac", seed=0, total_timesteps=10)
    with pytest.raises(ValueError, match="n_envs"):
        train_expert("cartpole", seed=0, hyperparams={"n_envs": 0})
    with pytest.raises(FileNotFoundError):
        load_expert("/nonexistent/expert.zip")


def test_load_rejects_foreign_files(tmp_path) -> None:
    bad = tmp_path / "x.zip"
    bad.write_text("not a zip")
    with pytest.raises(ValueError, match="not a stable-baselines3 model zip"):
        load_expert(bad)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "target"), [("cartpole-continuous", 1.0), ("pendulum", 0.95), ("acrobot", 0.95)]
)
def test_tuned_ppo_experts_reach_their_targets(name: str, target: float) -> None:
    model = train_expert(name, seed=0, progress_bar=False)
    result = evaluate_expert(model, name, n_episodes=100, seed=10_000)
    assert result["success_rate"] >= target, result
