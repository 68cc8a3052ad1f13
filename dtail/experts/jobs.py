"""The ``collect`` job: ``dtail experiment=collect env=<task> expert=<kind> n_demos=<n>``.

Steps: get the expert (train it, or load a cached one), collect ``n_demos`` demonstrations,
save them atomically with `dtail.data.save_demos`, print a summary table, write the same
numbers to ``<output_dir>/result.json`` and return them.

Experts by ``expert.algo``:

- ``ppo`` / ``trpo`` / ``sac``: loaded from ``expert.path`` (or a ``+expert_path=`` override)
  when given, else from ``<output_dir>/expert.zip`` when that exists, else trained with
  `dtail.experts.train_expert` (seed ``seed``, budget ``expert.total_timesteps`` or the tuned
  one, TensorBoard logs in ``<output_dir>/tensorboard``) and saved there;
- ``scripted``: Meta-World's shipped policy for the task (`dtail.experts.scripted_expert`);
- ``mpc``: the MPPI planner (`dtail.experts.mpc_expert`, ``expert.params`` override the tuned
  settings), seeded with ``seed``;
- ``adroit``: the scripted door controller or the hammer's reference replay
  (`dtail.experts.adroit_expert`, ``expert.params`` override the tuned parameters).

Demonstration episodes are seeded ``collect_seed + i`` with ``collect_seed = seed + 10000``
unless ``+collect_seed=`` is given, so they never start from a training env's first seed
(training sub-env i starts from ``seed + i``).

The run folder is locked while the job runs and records the config's fingerprint
(`dtail.run_folder`): rerunning with other settings in the same folder is refused, naming the
keys that differ, unless ``resume=false`` starts it over (its expert, demonstrations and
result are removed first); rerunning with the same settings reuses its ``expert.zip``.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from dtail._io import atomic_write
from dtail.run_folder import open_run_folder, resume_flag

__all__ = ["COLLECT_OWNED", "COLLECT_SEED_OFFSET", "format_summary", "run_collect"]

#: Offset between the run's seed and the first demonstration episode's seed.
COLLECT_SEED_OFFSET = 10_000

#: What the ``collect`` job writes in its run folder (globs): removed by ``resume=false``.
COLLECT_OWNED: tuple[str, ...] = (
    "stages.json",
    "expert.zip",
    "expert_vecnormalize.pkl",
    "demos.npz",
    "result.json",
    "tensorboard",
)


def _plain(value: Any) -> Any:
    if isinstance(value, DictConfig):
        return OmegaConf.to_container(value, resolve=True)
    return value


def _get_expert(
    cfg: DictConfig, name: str, physics: Any, out_dir: Path
) -> tuple[Any, dict[str, Any]]:
    expert_cfg = cfg.expert
    algo = str(expert_cfg.algo)
    info: dict[str, Any] = {"algo": algo}
    if algo == "scripted":
        from dtail.experts.scripted import scripted_expert

        return scripted_expert(name), info
    if algo == "mpc":
        from dtail.experts.mpc import mpc_expert

        params = _plain(expert_cfg.get("params")) or {}
        expert = mpc_expert(name, seed=int(cfg.seed), **params)
        info["mpc"] = dict(vars(expert.config))
        return expert, info
    if algo == "adroit":
        from dtail.experts.adroit import adroit_expert

        params = _plain(expert_cfg.get("params")) or {}
        door = adroit_expert(name, seed=int(cfg.seed), **params)
        info["adroit"] = dict(door.params)
        return door, info
    from dtail.experts.settings import RL_ALGOS
    from dtail.experts.training import load_expert, train_expert

    if algo not in RL_ALGOS:
        raise ValueError(
            f"unknown expert.algo {algo!r}; expected one of {', '.join(RL_ALGOS)}, scripted, mpc, "
            "adroit"
        )
    given = cfg.get("expert_path") or expert_cfg.get("path")
    path = Path(given) if given else out_dir / "expert.zip"
    model = None
    if path.is_file() or path.with_name(path.name + ".zip").is_file():
        start = time.perf_counter()
        try:
            model = load_expert(path)
        except (OSError, ValueError) as e:
            if given:
                raise
            # this folder's own expert, cut short while saving: trained again below
            print(f"dtail: not using the saved expert {path}: {e}", file=sys.stderr)
    if model is not None:
        info.update(expert_path=str(path), expert_source="loaded")
        info["load_seconds"] = time.perf_counter() - start
        loaded_task = getattr(model, "dtail_task", None)
        if loaded_task is not None and loaded_task != name:
            raise ValueError(
                f"the expert at {path} was trained on {loaded_task!r}, not on env {name!r}"
            )
        return model, info
    if given:
        raise FileNotFoundError(f"expert.path={str(given)!r}: no such model")
    model = train_expert(
        name,
        algo=algo,
        total_timesteps=expert_cfg.get("total_timesteps"),
        seed=int(cfg.seed),
        physics=physics,
        hyperparams=_plain(expert_cfg.get("hyperparams")) or None,
        save_path=path,
        tensorboard_log=out_dir / "tensorboard",
        progress_bar=True,
    )
    info.update(expert_path=str(path), expert_source="trained")
    info["train_seconds"] = float(getattr(model, "dtail_train_seconds", 0.0))
    info["total_timesteps"] = int(getattr(model, "dtail_settings", {})["total_timesteps"])
    return model, info


def format_summary(result: dict[str, Any]) -> str:
    """The summary table printed by `run_collect`."""
    rows = [
        ("env", result["env"]),
        ("expert", result["expert"]),
        ("episodes", f"{result['episodes']} kept / {result['attempts']} run"),
        ("success rate", f"{100 * result['success_rate']:.1f}% (of runs)"),
        ("return", f"{result['return_mean']:.2f} ± {result['return_std']:.2f} (kept)"),
        (
            "wall time",
            f"{result['wall_seconds']:.1f} s (collect {result['collect_seconds']:.1f} s)",
        ),
        ("demos", result["demos_path"]),
    ]
    width = max(len(k) for k, _ in rows)
    line = "-" * (width + 3 + max(len(str(v)) for _, v in rows))
    body = "\n".join(f"{k:<{width}} | {v}" for k, v in rows)
    return f"{line}\n{body}\n{line}"


def run_collect(cfg: DictConfig) -> dict[str, Any]:
    """Train or load an expert, collect demonstrations, save them, summarize.

    Config keys read: ``env.name``, ``env.physics``, ``expert.*`` (algo, total_timesteps,
    hyperparams, path, params), ``seed``, ``n_demos``, ``only_successful``,
    ``max_attempts``, ``demos_path`` (default ``<output_dir>/demos.npz``), ``output_dir``,
    and the optional ``collect_seed`` / ``expert_path``.

    Returns:
        ``{env, task, expert, algo, seed, collect_seed, episodes, attempts, successes,
        success_rate (of the episodes run), return_mean, return_std (of the kept ones),
        wall_seconds, collect_seconds, seconds_per_episode, demos_path, ...}`` plus the
        expert's ``train_seconds`` / ``expert_path`` where it has them.

    Raises:
        SystemExit: the run folder is in use by another run
            (`dtail.run_folder.RunFolderInUse`) or holds a run of other settings
            (`dtail.run_folder.ConfigMismatch`, naming the keys; ``resume=false`` starts
            over).
    """
    out_dir = Path(str(cfg.output_dir))
    with open_run_folder(
        out_dir, job="collect", cfg=cfg, owned=COLLECT_OWNED, resume=resume_flag(cfg)
    ):
        return _run_collect(cfg, out_dir)


def _run_collect(cfg: DictConfig, out_dir: Path) -> dict[str, Any]:
    from dtail.data import save_demos
    from dtail.experts.collect import collect_with_stats

    start = time.perf_counter()
    name = str(cfg.env.name)
    physics = _plain(cfg.env.get("physics")) or None
    expert, info = _get_expert(cfg, name, physics, out_dir)
    seed = int(cfg.seed)
    collect_seed = int(cfg.get("collect_seed") or seed + COLLECT_SEED_OFFSET)
    max_attempts = cfg.get("max_attempts")
    demos, stats = collect_with_stats(
        expert,
        name,
        n=int(cfg.n_demos),
        seed=collect_seed,
        physics=physics,
        only_successful=bool(cfg.get("only_successful", True)),
        max_attempts=None if max_attempts is None else int(max_attempts),
        progress=True,
    )
    demos_path = Path(str(cfg.demos_path)) if cfg.get("demos_path") else out_dir / "demos.npz"
    demos_path.parent.mkdir(parents=True, exist_ok=True)
    save_demos(demos, demos_path)
    returns = demos.returns
    result: dict[str, Any] = {
        "env": name,
        "task": demos.task,
        "domain": demos.domain.to_dict(),
        "expert": demos.expert,
        **info,
        "seed": seed,
        "collect_seed": collect_seed,
        "episodes": len(demos),
        "attempts": stats.attempts,
        "successes": stats.successes,
        "success_rate": stats.successes / stats.attempts,
        "return_mean": float(np.mean(returns)),
        "return_std": float(np.std(returns)),
        "collect_seconds": stats.seconds,
        "seconds_per_episode": stats.seconds / stats.attempts,
        "wall_seconds": time.perf_counter() - start,
        "demos_path": str(demos_path),
    }
    print(format_summary(result))
    out = out_dir / "result.json"
    atomic_write(out, lambda f: f.write(json.dumps(result, indent=2, default=str).encode()))
    print(f"result written to {out}")
    return result
