"""PPO on the true reward: the "PPO" upper-bound row of the result tables.

`train_ppo` delegates to `dtail.experts.train_expert` when that function exists (it holds the
tuned per-task settings under ``dtail/configs/expert/``), so the "PPO" row and the expert that
provides the demonstrations are the same training recipe. When `dtail.experts` does not
provide it (or ``use_expert=False``), `train_ppo` trains SB3 PPO directly on the native env
with the defaults of ``dtail/configs/baseline/ppo_finetune.yaml`` — the settings measured on
pendulum and cartpole-continuous (docs/baselines.md); other tasks should pass their own
``hyperparams``.
"""

from __future__ import annotations

import numbers
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from stable_baselines3 import PPO
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from dtail.baselines._hyperparams import load_config, resolve_hyperparams
from dtail.baselines._normalize import NativeVecNormalize
from dtail.envs import get_task, make_env
from dtail.envs.physics import Physics

__all__ = ["train_ppo"]


def _expert_trainer() -> Any | None:
    try:
        from dtail.experts import train_expert
    except ImportError:
        return None
    return train_expert


def _native_vec_env(task: str, n_envs: int, *, seed: int, physics: Physics | None) -> VecEnv:
    def factory(i: int) -> Any:
        return lambda: Monitor(make_env(task, seed=seed + i, physics=physics))

    return DummyVecEnv([factory(i) for i in range(n_envs)])


def train_ppo(
    task: str,
    *,
    total_timesteps: int,
    seed: int,
    physics: Physics | None = None,
    hyperparams: Mapping[str, Any] | str | Path | None = None,
    n_envs: int | None = None,
    use_expert: bool = True,
    device: str = "cpu",
    tensorboard_log: str | None = None,
    progress_bar: bool = False,
) -> PPO:
    """Train SB3 PPO on ``task``'s true reward in its native spaces.

    Args:
        task: a dtail task name (Box or Discrete actions).
        total_timesteps: env steps of training.
        seed: seeds the model; sub-env i is seeded ``seed + i``.
        physics: MuJoCo overrides (`dtail.envs.make_env`).
        hyperparams: PPO keyword arguments (or a YAML path). With `dtail.experts`, passed
            to ``train_expert`` (merged over its tuned per-task settings); otherwise merged
            over ``ppo_finetune.yaml``'s ``hyperparams``.
        n_envs: sub-envs; ``None``: the tuned per-task value of ``train_expert``, or the
            YAML's ``n_envs`` on the direct path.
        use_expert: use `dtail.experts.train_expert` when it exists.
        device: torch device.
        tensorboard_log: TensorBoard folder.
        progress_bar: show SB3's progress bar.

    Returns:
        The trained `PPO` model. On the direct path with ``normalize`` set, its
        ``get_vec_normalize_env()`` holds the observation statistics that ``predict`` needs.

    Raises:
        ValueError: an unknown task, bad budget or seed, or a bad hyper-parameter.
    """
    get_task(task)
    if (
        isinstance(total_timesteps, bool)
        or not isinstance(total_timesteps, numbers.Integral)
        or total_timesteps < 1
    ):
        raise ValueError(f"total_timesteps must be a positive int, got {total_timesteps!r}")
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise ValueError(f"seed must be an int, got {seed!r}")
    trainer = _expert_trainer() if use_expert else None
    if trainer is not None:
        if isinstance(hyperparams, str | Path):
            data = load_config(hyperparams)
            hyperparams = data.get("hyperparams", data)
        overrides = dict(hyperparams or {})
        if n_envs is not None:
            overrides["n_envs"] = int(n_envs)
        return trainer(
            task,
            algo="ppo",
            total_timesteps=int(total_timesteps),
            seed=int(seed),
            physics=physics,
            hyperparams=overrides,
            tensorboard_log=tensorboard_log,
            progress_bar=progress_bar,
            device=device,
        )
    settings = resolve_hyperparams(hyperparams)
    if n_envs is None:
        n_envs = int(load_config().get("n_envs", 8))
    venv = _native_vec_env(task, int(n_envs), seed=int(seed), physics=physics)
    if settings.normalize is not None:
        kwargs: dict[str, Any] = {"gamma": float(settings.ppo_kwargs.get("gamma", 0.99))}
        kwargs.update(settings.normalize)
        n_native = int(venv.observation_space.shape[0])  # type: ignore[index]
        venv = NativeVecNormalize(venv, n_native=n_native, **kwargs)
    model = PPO(
        settings.policy,
        venv,
        seed=int(seed),
        device=device,
        tensorboard_log=tensorboard_log,
        **settings.ppo_kwargs,
    )
    model.learn(int(total_timesteps), tb_log_name=f"ppo_{task}", progress_bar=progress_bar)
    return model
