"""PPOFineTune and train_ppo on tiny budgets (the measured run is a `slow` test)."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback

from dtail.baselines import PPOFineTune, train_ppo
from dtail.baselines._evaluation import evaluate_episodes
from dtail.envs import make_env

SOURCE, TARGET = "pendulum", "cartpole-continuous"
#: A few-thousand-step configuration: rollouts of 2 × 128 steps, 2 epochs.
TINY: dict[str, Any] = {"n_steps": 128, "batch_size": 128, "n_epochs": 2}


def _state(model: PPOFineTune) -> dict[str, torch.Tensor]:
    return {k: v.detach().clone() for k, v in model.model.policy.state_dict().items()}


def _assert_same(a: dict[str, torch.Tensor], b: dict[str, torch.Tensor]) -> None:
    assert a.keys() == b.keys()
    for key in a:
        torch.testing.assert_close(a[key], b[key], rtol=0, atol=0, msg=key)


class _StateAtStart(BaseCallback):
    def __init__(self) -> None:
        super().__init__()
        self.state: dict[str, torch.Tensor] | None = None

    def _on_training_start(self) -> None:
        self.state = {k: v.detach().clone() for k, v in self.model.policy.state_dict().items()}

    def _on_step(self) -> bool:
        return True


@pytest.fixture(scope="module")
def trained() -> dict[str, Any]:
    """A model after a tiny source phase and a tiny target phase, with snapshots."""
    torch.set_num_threads(1)
    model = PPOFineTune(SOURCE, TARGET, seed=0, hyperparams=TINY, n_envs=2)
    initial = _state(model)
    model.train_source(1500)
    after_source = _state(model)
    adam_steps_source = _adam_steps(model)
    optimizer = model.model.policy.optimizer
    at_target_start = _StateAtStart()
    model.train_target(1500, callback=at_target_start)
    return {
        "model": model,
        "initial": initial,
        "after_source": after_source,
        "adam_steps_source": adam_steps_source,
        "optimizer": optimizer,
        "at_target_start": at_target_start.state,
    }


def _adam_steps(model: PPOFineTune) -> float:
    states = model.model.policy.optimizer.state.values()
    return max(float(s["step"]) for s in states)


def test_both_phases_train(trained: dict[str, Any]) -> None:
    model: PPOFineTune = trained["model"]
    src, tgt = model.records["source"], model.records["target"]
    assert (src.task, tgt.task) == (SOURCE, TARGET)
    assert src.env_steps == 1536 and tgt.env_steps == 1536  # whole rollouts of 2 x 128
    assert src.wall_time_s > 0 and tgt.wall_time_s > 0
    assert src.calls == tgt.calls == 1
    assert model.phase == "target"
    assert (model.obs_dim, model.act_dim) == (4, 1)


def test_weights_carried_over(trained: dict[str, Any]) -> None:
    initial, after_source = trained["initial"], trained["after_source"]
    # the source phase trained the weights …
    assert any(not torch.equal(initial[k], after_source[k]) for k in initial)
    # … the target phase started from exactly those weights …
    _assert_same(trained["at_target_start"], after_source)
    # … and changed them.
    final = _state(trained["model"])
    assert any(not torch.equal(final[k], after_source[k]) for k in final)


def test_optimizer_state_kept(trained: dict[str, Any]) -> None:
    model: PPOFineTune = trained["model"]
    assert model.model.policy.optimizer is trained["optimizer"]
    # Adam's step count continued from the source phase instead of restarting
    # (6 rollouts x 2 epochs x 2 minibatches per phase).
    assert trained["adam_steps_source"] == 24
    assert _adam_steps(model) == 48


@pytest.mark.parametrize(("task", "d_obs"), [(SOURCE, 3), (0, 3), (TARGET, 4), (1, 4)])
def test_predict_returns_native_actions(trained: dict[str, Any], task: Any, d_obs: int) -> None:
    model: PPOFineTune = trained["model"]
    name = task if isinstance(task, str) else (SOURCE, TARGET)[task]
    env = make_env(name, seed=3)
    obs, _ = env.reset()
    action, state = model.predict(obs, task=task)
    assert state is None
    assert action.shape == env.action_space.shape == (1,)
    assert env.action_space.contains(action)
    batch = np.stack([env.observation_space.sample() for _ in range(16)])
    actions, _ = model.predict(batch, task=task, deterministic=False)
    assert actions.shape == (16, 1)
    assert np.all(actions >= env.action_space.low) and np.all(actions <= env.action_space.high)
    assert batch.shape[1] == d_obs


def test_predict_default_task_is_current_phase(trained: dict[str, Any]) -> None:
    model: PPOFineTune = trained["model"]
    obs = np.array([0.1, -0.2, 0.05, 0.3], dtype=np.float32)
    np.testing.assert_array_equal(model.predict(obs)[0], model.predict(obs, task=TARGET)[0])


def test_predict_bad_input(trained: dict[str, Any]) -> None:
    model: PPOFineTune = trained["model"]
    with pytest.raises(ValueError, match=r"'pendulum'.*\(3,\).*got \(4,\)"):
        model.predict(np.zeros(4), task=SOURCE)
    with pytest.raises(ValueError, match="unknown task 'door'"):
        model.predict(np.zeros(4), task="door")
    with pytest.raises(ValueError, match="0 \\(source\\) or 1"):
        model.predict(np.zeros(4), task=2)


def test_evaluates_with_a_local_loop(trained: dict[str, Any]) -> None:
    result = evaluate_episodes(
        trained["model"], SOURCE, n_episodes=2, seed=1_000_000, predict_kwargs={"task": SOURCE}
    )
    assert result.n_episodes == 2 and 0.0 <= result.success_rate <= 1.0
    assert result.mean_length == 200


def test_save_load_round_trip(trained: dict[str, Any], tmp_path: Path) -> None:
    model: PPOFineTune = trained["model"]
    path = model.save(tmp_path / "finetune")
    assert path == tmp_path / "finetune.zip" and path.exists()
    loaded = PPOFineTune.load(path)
    assert loaded.tasks == model.tasks and loaded.phase == "target"
    assert loaded.records == model.records
    _assert_same(_state(loaded), _state(model))
    rng = np.random.default_rng(0)
    for task, d in ((SOURCE, 3), (TARGET, 4)):
        obs = rng.normal(size=(32, d)).astype(np.float32)
        np.testing.assert_array_equal(
            loaded.predict(obs, task=task)[0], model.predict(obs, task=task)[0]
        )
    # the loaded model keeps training on the target task
    loaded.train_target(256)
    assert loaded.records["target"].env_steps == model.records["target"].env_steps + 256


def test_phase_order_is_enforced() -> None:
    model = PPOFineTune(SOURCE, TARGET, seed=0, hyperparams=TINY, n_envs=2)
    with pytest.raises(RuntimeError, match="train_target before train_source"):
        model.train_target(256)
    model.train_source(256)
    model.train_target(256)
    with pytest.raises(RuntimeError, match="train_source after train_target"):
        model.train_source(256)


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match=r"'cartpole'.*'cartpole-continuous'"):
        PPOFineTune(SOURCE, "cartpole", seed=0)
    with pytest.raises(ValueError, match="did you mean 'pendulum'"):
        PPOFineTune("pendulm", TARGET, seed=0)
    with pytest.raises(ValueError, match=r"unknown PPO hyper-parameters.*'n_step'"):
        PPOFineTune(SOURCE, TARGET, seed=0, hyperparams={"n_step": 4})
    with pytest.raises(ValueError, match="seed"):
        PPOFineTune(SOURCE, TARGET, seed=0, hyperparams={"seed": 4})
    with pytest.raises(ValueError, match="gamma"):
        PPOFineTune(SOURCE, TARGET, seed=0, hyperparams={"gamma": 1.5})
    with pytest.raises(ValueError, match="learning_rate"):
        PPOFineTune(SOURCE, TARGET, seed=0, hyperparams={"learning_rate": "fast"})
    with pytest.raises(ValueError, match="total_timesteps"):
        PPOFineTune(SOURCE, TARGET, seed=0, hyperparams=TINY, n_envs=1).train_source(0)


def test_hyperparams_defaults_dict_and_yaml(tmp_path: Path) -> None:
    model = PPOFineTune(SOURCE, TARGET, seed=0, n_envs=1)
    assert model.model.gamma == 0.95 and model.model.use_sde and model.model.n_steps == 256
    yaml_file = tmp_path / "hp.yaml"
    yaml_file.write_text(
        "hyperparams:\n  n_steps: 64\n  batch_size: 64\n  learning_rate: lin_3e-4\n"
        "  policy_kwargs: {net_arch: [16], activation_fn: relu}\n"
    )
    model = PPOFineTune(SOURCE, TARGET, seed=0, n_envs=1, hyperparams=yaml_file)
    assert model.model.n_steps == 64 and model.model.gamma == 0.95
    assert model.model.lr_schedule(1.0) == pytest.approx(3e-4)
    assert model.model.lr_schedule(0.5) == pytest.approx(1.5e-4)
    assert isinstance(model.model.policy.mlp_extractor.policy_net[1], torch.nn.ReLU)
    model = PPOFineTune.from_config(seed=0, n_envs=1)
    assert model.tasks == (SOURCE, TARGET)


def test_one_hot_and_normalization_per_task(tmp_path: Path) -> None:
    torch.set_num_threads(1)
    model = PPOFineTune(
        SOURCE,
        TARGET,
        seed=1,
        n_envs=2,
        one_hot_task=True,
        hyperparams={**TINY, "normalize": {"norm_reward": False}},
    )
    assert model.model.observation_space.shape == (6,)
    model.train_source(512)
    model.train_target(512)
    source_norm, target_norm = model._normalizers[0], model._normalizers[1]
    assert not source_norm.training and target_norm.training
    # per-task statistics; the one-hot dims pass through unnormalized
    assert not np.allclose(source_norm.obs_rms.mean[:3], target_norm.obs_rms.mean[:3])
    padded = np.array([[0.5, 0.5, 1.0, 0.0, 1.0, 0.0]], dtype=np.float32)
    np.testing.assert_array_equal(source_norm.normalize_obs(padded)[0, 3:], [0.0, 1.0, 0.0])
    path = model.save(tmp_path / "norm.zip")
    loaded = PPOFineTune.load(path)
    rng = np.random.default_rng(1)
    for task, d in ((SOURCE, 3), (TARGET, 4)):
        obs = rng.normal(size=(8, d)).astype(np.float32)
        np.testing.assert_allclose(
            loaded.predict(obs, task=task)[0], model.predict(obs, task=task)[0], atol=1e-6
        )


def test_train_ppo_direct() -> None:
    torch.set_num_threads(1)
    model = train_ppo(
        SOURCE, total_timesteps=256, seed=0, hyperparams=TINY, n_envs=2, use_expert=False
    )
    assert isinstance(model, PPO)
    assert model.num_timesteps == 256
    action, _ = model.predict(make_env(SOURCE, seed=0).reset()[0], deterministic=True)
    assert action.shape == (1,)
    discrete = train_ppo(
        "cartpole",
        total_timesteps=256,
        seed=0,
        hyperparams={**TINY, "use_sde": False},
        n_envs=2,
        use_expert=False,
    )
    assert discrete.action_space.n == 2  # type: ignore[attr-defined]
    with pytest.raises(ValueError, match="total_timesteps"):
        train_ppo(SOURCE, total_timesteps=0, seed=0)


def test_state_dict_snapshot_is_a_copy(trained: dict[str, Any]) -> None:
    snapshot = copy.deepcopy(trained["after_source"])
    _assert_same(snapshot, trained["after_source"])


def test_train_ppo_uses_train_expert(monkeypatch: pytest.MonkeyPatch) -> None:
    import dtail.experts

    calls: list[tuple[str, dict[str, Any]]] = []

    def fake_train_expert(name: str, **kwargs: Any) -> str:
        calls.append((name, kwargs))
        return "model"

    monkeypatch.setattr(dtail.experts, "train_expert", fake_train_expert)
    out = train_ppo("cartpole", total_timesteps=1000, seed=3, hyperparams={"gamma": 0.9}, n_envs=4)
    assert out == "model"
    name, kwargs = calls[0]
    assert name == "cartpole" and kwargs["algo"] == "ppo"
    assert kwargs["total_timesteps"] == 1000 and kwargs["seed"] == 3
    assert kwargs["hyperparams"] == {"gamma": 0.9, "n_envs": 4}


@pytest.mark.slow
def test_finetuning_reaches_target_success() -> None:
    """The measured run of docs/baselines.md (seed 0, default budgets), on 20 episodes."""
    from dtail.baselines._hyperparams import load_config

    torch.set_num_threads(1)
    budgets = load_config()["total_timesteps"]
    model = PPOFineTune(SOURCE, TARGET, seed=0)
    model.train_source(budgets["source"])
    before = evaluate_episodes(
        model, SOURCE, n_episodes=20, seed=1_000_000, predict_kwargs={"task": SOURCE}
    )
    model.train_target(budgets["target"])
    target = evaluate_episodes(
        model, TARGET, n_episodes=20, seed=1_000_000, predict_kwargs={"task": TARGET}
    )
    after = evaluate_episodes(
        model, SOURCE, n_episodes=20, seed=1_000_000, predict_kwargs={"task": SOURCE}
    )
    assert before.success_rate >= 0.9
    assert target.success_rate >= 0.9
    assert after.success_rate <= before.success_rate  # fine-tuning does not protect the source
