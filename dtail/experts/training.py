"""RL experts: SB3 PPO / sb3-contrib TRPO / SB3 SAC trained on the true env reward.

`train_expert` builds the task's training envs (a single-process ``DummyVecEnv`` of
``n_envs`` copies, sub-env i seeded ``seed + i``, each in a ``Monitor``; a ``VecNormalize``
on top when the tuned settings say so), trains with the tuned settings of
``dtail/configs/expert/tuned/<algo>.yaml`` (`dtail.experts.settings`) and optionally saves the
model as a zip with its normalization statistics beside it (`vecnormalize_path`).
`load_expert` brings both back. The task, physics and algo travel inside the zip (as the
model attributes ``dtail_task``, ``dtail_physics`` and ``dtail_algo``).
"""

from __future__ import annotations

import functools
import json
import numbers
import time
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from dtail.experts.settings import RL_ALGOS, TunedSettings, resolve_hyperparams, tuned_settings

if TYPE_CHECKING:
    import gymnasium as gym
    from stable_baselines3.common.base_class import BaseAlgorithm
    from stable_baselines3.common.vec_env import VecEnv

__all__ = ["load_expert", "train_expert", "training_settings", "vecnormalize_path"]

_SPECIAL_KEYS = ("n_envs", "normalize", "policy")


def _algo_class(algo: str) -> type[BaseAlgorithm]:
    if algo == "ppo":
        from stable_baselines3 import PPO

        return PPO
    if algo == "sac":
        from stable_baselines3 import SAC

        return SAC
    if algo == "trpo":
        from sb3_contrib import TRPO

        return TRPO
    raise ValueError(f"unknown algo {algo!r}; expected one of {', '.join(RL_ALGOS)}")


def vecnormalize_path(model_path: str | Path) -> Path:
    """Where the VecNormalize statistics of the model saved at ``model_path`` live.

    ``runs/expert.zip`` → ``runs/expert_vecnormalize.pkl``.
    """
    path = Path(model_path)
    stem = path.name.removesuffix(".zip")
    return path.with_name(f"{stem}_vecnormalize.pkl")


def _monitored_env(name: str, seed: int, physics: Mapping[str, Any] | None) -> gym.Env[Any, Any]:
    from stable_baselines3.common.monitor import Monitor

    from dtail.envs import make_env

    return Monitor(make_env(name, seed=seed, physics=physics))


def training_settings(
    name: str,
    *,
    algo: str = "ppo",
    total_timesteps: int | None = None,
    hyperparams: Mapping[str, Any] | None = None,
) -> TunedSettings:
    """The settings `train_expert` would use: the tuned ones with the caller's overrides.

    ``hyperparams`` is merged over the tuned hyper-parameters; its keys ``n_envs``,
    ``normalize`` and ``policy`` set those settings instead.

    Raises:
        ValueError: unknown algo or env, or a budget / ``n_envs`` that is not a positive int.
    """
    settings = tuned_settings(algo, name)
    overrides = dict(hyperparams or {})
    if "n_envs" in overrides:
        n_envs = overrides.pop("n_envs")
        if isinstance(n_envs, bool) or not isinstance(n_envs, numbers.Integral) or n_envs < 1:
            raise ValueError(f"hyperparams['n_envs'] must be a positive int, got {n_envs!r}")
        settings.n_envs = int(n_envs)
    if "normalize" in overrides:
        from dtail.experts.settings import _normalize_arg

        settings.normalize = _normalize_arg(overrides.pop("normalize"), "hyperparams['normalize']")
    if "policy" in overrides:
        settings.policy = str(overrides.pop("policy"))
    settings.hyperparams.update(overrides)
    if total_timesteps is not None:
        if (
            isinstance(total_timesteps, bool)
            or not isinstance(total_timesteps, numbers.Real)
            or int(total_timesteps) != total_timesteps
        ):
            raise ValueError(f"total_timesteps must be a positive int, got {total_timesteps!r}")
        if total_timesteps <= 0:
            raise ValueError(f"total_timesteps must be > 0, got {total_timesteps!r}")
        settings.total_timesteps = int(total_timesteps)
    return settings


def train_expert(
    name: str,
    *,
    algo: str = "ppo",
    total_timesteps: int | None = None,
    seed: int,
    physics: Mapping[str, Any] | None = None,
    hyperparams: Mapping[str, Any] | None = None,
    save_path: str | Path | None = None,
    tensorboard_log: str | Path | None = None,
    progress_bar: bool = True,
    verbose: int = 0,
    device: str = "cpu",
    torch_threads: int | None = 1,
) -> BaseAlgorithm:
    """Train an RL expert for task ``name`` on the true env reward.

    Args:
        name: a registered task (`dtail.envs.task_names`).
        algo: ``"ppo"`` (SB3), ``"trpo"`` (sb3-contrib) or ``"sac"`` (SB3, Box actions only).
        total_timesteps: training budget in env steps; ``None``: the tuned budget.
        seed: seeds the algorithm (torch, numpy, action sampling) and the envs (sub-env i
            starts from ``seed + i``; later resets continue each env's random stream).
        physics: MuJoCo overrides applied to every training env (`dtail.envs.make_env`).
        hyperparams: merged over the tuned hyper-parameters (`training_settings`).
        save_path: where to save the model (``.zip`` appended by SB3 if missing); the
            VecNormalize statistics, if any, go to `vecnormalize_path` of it.
        tensorboard_log: folder for TensorBoard logs (run ``<algo>_<name>_<n>``).
        progress_bar: show SB3's tqdm/rich progress bar.
        verbose: SB3 verbosity (0: quiet, 1: training stats).
        device: torch device of the policy (``"cpu"`` is fastest for these small MLPs).
        torch_threads: torch's intra-op threads during training (restored afterwards);
            ``None`` leaves torch's setting. One thread is fastest for these small MLPs:
            measured on the shared 2-core machine, 8k CartPole steps took 2.3 s on one
            thread and 28.9 s on two (docs/experts.md).

    Returns:
        The trained model. ``model.get_vec_normalize_env()`` holds the normalization (or is
        None); ``model.dtail_train_seconds`` is the wall time of ``learn``.

    Raises:
        ValueError: unknown algo or env, a budget ≤ 0, or SAC on a discrete action space.
    """
    if algo not in RL_ALGOS:
        raise ValueError(f"unknown algo {algo!r}; expected one of {', '.join(RL_ALGOS)}")
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
        raise ValueError(f"seed must be an int, got {seed!r}")
    seed = int(seed)
    settings = training_settings(
        name, algo=algo, total_timesteps=total_timesteps, hyperparams=hyperparams
    )
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    venv: VecEnv = DummyVecEnv(
        [functools.partial(_monitored_env, name, seed + i, physics) for i in range(settings.n_envs)]
    )
    import gymnasium as gym

    if algo == "sac" and not isinstance(venv.action_space, gym.spaces.Box):
        venv.close()
        raise ValueError(f"algo 'sac' needs a Box action space; {name!r} has {venv.action_space}")
    applied_physics = venv.env_method("get_wrapper_attr", "physics", indices=0)[0]
    resolved = resolve_hyperparams(settings.hyperparams)
    if settings.normalize is not None:
        kwargs = dict(settings.normalize)
        kwargs.setdefault("gamma", float(resolved.get("gamma", 0.99)))
        venv = VecNormalize(venv, **kwargs)
    cls = _algo_class(algo)
    model = cls(
        settings.policy,
        venv,
        seed=seed,
        verbose=verbose,
        device=device,
        tensorboard_log=None if tensorboard_log is None else str(tensorboard_log),
        **resolved,
    )
    model.dtail_task = name  # type: ignore[attr-defined]
    model.dtail_physics = json.loads(json.dumps(applied_physics))  # type: ignore[attr-defined]
    model.dtail_algo = algo  # type: ignore[attr-defined]
    model.dtail_settings = {  # type: ignore[attr-defined]
        "source": settings.source,
        "total_timesteps": settings.total_timesteps,
        "n_envs": settings.n_envs,
        "normalize": settings.normalize,
        "policy": settings.policy,
        "hyperparams": json.loads(json.dumps(settings.hyperparams, default=str)),
    }
    import torch

    threads_before = torch.get_num_threads()
    if torch_threads is not None:
        torch.set_num_threads(int(torch_threads))
    start = time.perf_counter()
    try:
        model.learn(
            total_timesteps=settings.total_timesteps,
            progress_bar=progress_bar,
            tb_log_name=f"{algo}_{name}",
        )
    finally:
        torch.set_num_threads(threads_before)
    model.dtail_train_seconds = time.perf_counter() - start  # type: ignore[attr-defined]
    if save_path is not None:
        save_expert(model, save_path)
    return model


def save_expert(model: BaseAlgorithm, path: str | Path) -> Path:
    """Save ``model`` as a zip and, if it has one, its VecNormalize beside it.

    Both files are written atomically (temporary file + rename); the zip's comment holds a
    SHA-256 of its members and of the VecNormalize file, verified by `load_expert`.

    Returns:
        The path of the zip.
    """
    import io
    import pickle

    from dtail._io import atomic_write
    from dtail.experts.safe_load import with_checksum_comment

    path = Path(path)
    if path.suffix != ".zip":
        path = path.with_name(path.name + ".zip")
    path.parent.mkdir(parents=True, exist_ok=True)
    buf = io.BytesIO()
    model.save(buf)
    stats = b""
    vec_normalize = model.get_vec_normalize_env()
    if vec_normalize is not None:
        stats = pickle.dumps(vec_normalize)  # what VecNormalize.save writes
        atomic_write(vecnormalize_path(path), lambda f: f.write(stats))
    else:
        vecnormalize_path(path).unlink(missing_ok=True)  # stale statistics of another model
    blob = with_checksum_comment(buf.getvalue(), extra=stats)
    atomic_write(path, lambda f: f.write(blob))
    return path


def _read_zip_data(path: Path, extra: bytes | None = None) -> dict[str, Any]:
    from dtail.experts.safe_load import read_sb3_zip

    return read_sb3_zip(path, name=str(path), extra=extra)


def load_expert(
    path: str | Path,
    *,
    algo: str | None = None,
    device: str = "cpu",
) -> BaseAlgorithm:
    """Load an expert saved by `train_expert`, with its VecNormalize statistics if any.

    Args:
        path: the model zip (``.zip`` may be left out).
        algo: ``"ppo"``, ``"trpo"`` or ``"sac"``; ``None``: read from the zip (models saved
            by `train_expert` record it).
        device: torch device.

    Returns:
        The model. Where statistics exist at `vecnormalize_path`, the model's env is that
        ``VecNormalize`` (frozen: ``training=False``, ``norm_reward=False``) over one copy of
        the task's env, so ``model.get_vec_normalize_env().normalize_obs`` prepares
        observations for ``model.predict`` (`dtail.experts.collect_demos` does this).

    Raises:
        FileNotFoundError: no such file.
        ValueError: not an SB3 zip, unknown algo, or no algo recorded and none given.
    """
    path = Path(path)
    if not path.is_file() and path.with_name(path.name + ".zip").is_file():
        path = path.with_name(path.name + ".zip")
    if not path.is_file():
        raise FileNotFoundError(f"no expert model at {path}")
    from dtail.experts.safe_load import safe_sb3_load, safe_vecnormalize_load

    stats = vecnormalize_path(path)
    stats_bytes = stats.read_bytes() if stats.is_file() else None
    data = _read_zip_data(path, stats_bytes)
    if algo is None:
        algo = data.get("dtail_algo")
        if algo is None:
            raise ValueError(
                f"{path} does not record its algorithm (not saved by dtail); pass algo="
                f"{' | '.join(repr(a) for a in RL_ALGOS)}"
            )
    cls = _algo_class(str(algo))
    if stats_bytes is None:
        return safe_sb3_load(cls, path, name=str(path), device=device)
    task = data.get("dtail_task")
    if task is None:
        raise ValueError(
            f"{path} has VecNormalize statistics ({stats}) but records no dtail task to "
            "rebuild its env"
        )
    from stable_baselines3.common.vec_env import DummyVecEnv

    physics = data.get("dtail_physics") or None
    venv = DummyVecEnv([functools.partial(_monitored_env, str(task), 0, physics)])
    vec_normalize = safe_vecnormalize_load(stats_bytes, venv, name=str(stats))
    vec_normalize.training = False
    vec_normalize.norm_reward = False
    return safe_sb3_load(
        cls, path, name=str(path), extra=stats_bytes, env=vec_normalize, device=device
    )
