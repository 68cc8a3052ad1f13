"""The chapter-5 experiment pipeline, from `pip install` to a results table:

  experts → demonstrations → DTAIL-GAN source training → adaptation (the configured
  repetition schedule, and `never` for the fine-tuning baseline) → PPO + fine-tuning →
  evaluation (100 deterministic episodes on held-out seeds) → result.json, results.md,
  plots.

Every stage checkpoints into the run folder; running the same command with the same run
folder (`hydra.run.dir=...`) resumes where it stopped. A finished stage records its
evaluations in `stages.json` and is not run again.
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from dtail._io import atomic_write
from dtail.data import Demonstrations, from_minari, load_demos, save_demos

__all__ = ["get_demonstrations", "run_dtail_experiment"]

METHOD_DTAIL = "DTAIL-GAN"
METHOD_DTAIL_FT = "DTAIL-GAN + fine-tuning"
METHOD_PPO_FT = "PPO + fine-tuning"
METHOD_PPO = "PPO"


def _plain(node: Any) -> Any:
    return OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else node


def _cache_dir(cfg: DictConfig) -> Path:
    given = cfg.demos.get("cache_dir")
    if given:
        return Path(str(given)).expanduser()
    return Path(os.environ.get("DTAIL_CACHE", "~/.cache/dtail")).expanduser() / "demos"


def get_demonstrations(
    task: Mapping[str, Any],
    spec: Mapping[str, Any],
    *,
    n: int,
    seed: int,
    cache_dir: Path,
    out_dir: Path,
) -> tuple[Demonstrations, dict[str, Any]]:
    """Demonstrations of `task` as `spec` says: a user's file or Minari dataset (`path`), a
    cached collection, or a freshly trained / scripted / MPC expert.

    `spec`: `{"kind": "ppo" | "trpo" | "sac" | "scripted" | "mpc" | "minari" | "file",
    "path": ..., "total_timesteps": ..., "hyperparams": {...}}`.
    """
    name, physics = str(task["name"]), task.get("physics") or None
    kind = str(spec.get("kind", "ppo"))
    info: dict[str, Any] = {"kind": kind}
    if kind in ("file", "minari"):
        path = spec.get("path")
        if not path:
            raise SystemExit(
                f"dtail: demonstrations of {name!r} come from a {kind} but no path was given: set "
                "demos.source_expert.path / demos.target_expert.path to a .npz file or a local "
                "Minari dataset (e.g. D4RL/door/human-v2 under $MINARI_DATASETS_PATH)"
            )
        try:
            demos = load_demos(path) if kind == "file" else from_minari(str(path), task=name)
        except FileNotFoundError as e:
            raise SystemExit(
                f"dtail: no demonstrations of {name!r} at {path!r} ({e}). Collect them with "
                f"`dtail experiment=collect env={name} expert=mpc n_demos={n}` or place a Minari "
                "dataset there (see docs/experts.md)."
            ) from e
        if len(demos) > n:
            demos = demos[:n]
        info["path"] = str(path)
        return demos, info
    cache = cache_dir / f"{name}-{kind}-seed{seed}-n{n}.npz"
    if cache.exists():
        info["cache"] = str(cache)
        saved = out_dir / f"expert-{name}.zip"
        if kind in ("ppo", "trpo", "sac") and saved.exists():
            from dtail.experts import load_expert

            info["expert"] = load_expert(saved)
            info["expert_path"] = str(saved)
        return load_demos(cache), info
    from dtail.experts import collect_demos

    t0 = time.perf_counter()
    if kind == "scripted":
        from dtail.experts import scripted_expert

        expert: Any = scripted_expert(name)
    elif kind == "mpc":
        from dtail.experts.mpc import mpc_expert

        expert = mpc_expert(name, seed=seed, **(spec.get("params") or {}))
    else:
        from dtail.experts import train_expert

        expert = train_expert(
            name,
            algo=kind,
            total_timesteps=spec.get("total_timesteps"),
            seed=seed,
            physics=physics,
            hyperparams=spec.get("hyperparams") or None,
            save_path=out_dir / f"expert-{name}.zip",
            progress_bar=True,
        )
        info["expert_path"] = str(out_dir / f"expert-{name}.zip")
    info["expert_seconds"] = time.perf_counter() - t0
    demos = collect_demos(expert, name, n=n, seed=seed, physics=physics, progress=False)
    cache.parent.mkdir(parents=True, exist_ok=True)
    save_demos(demos, cache)
    info["cache"] = str(cache)
    info["expert"] = expert
    return demos, info


class _Stages:
    """`stages.json`: finished stages and their results (the resume record)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.data: dict[str, Any] = json.loads(path.read_text()) if path.exists() else {}

    def done(self, name: str) -> bool:
        return name in self.data

    def get(self, name: str) -> Any:
        return self.data[name]

    def put(self, name: str, value: Any) -> None:
        self.data[name] = value
        text = json.dumps(self.data, indent=2, default=str)
        atomic_write(self.path, lambda f: f.write(text.encode("utf-8")))


def run_dtail_experiment(cfg: DictConfig) -> dict[str, Any]:
    """The `dtail` job (see the module docstring). Returns the result dict it writes."""
    from dtail.adaptation import make_schedule
    from dtail.agents import DTAILGAN, DTAILGANConfig
    from dtail.eval import (
        AdaptationReport,
        EvalResult,
        method_summary,
        plot_embeddings_tsne,
        plot_success_curves,
        source_summary,
        thesis_tables,
        write_result,
    )
    from dtail.eval import evaluate as run_eval

    t_start = time.perf_counter()
    out = Path(str(cfg.output_dir))
    out.mkdir(parents=True, exist_ok=True)
    ckpt_dir = out / "checkpoints"
    seed = int(cfg.seed)
    if cfg.get("torch_threads"):
        torch.set_num_threads(int(cfg.torch_threads))
    name = str(cfg.experiment_name)
    source, target = _plain(cfg.source), _plain(cfg.target)
    agent_cfg = DTAILGANConfig.from_dict(_plain(cfg.agent))
    stages = _Stages(out / "stages.json")
    if stages.done("config") and stages.get("config") != agent_cfg.to_dict():
        raise SystemExit(
            f"dtail: {out} holds a run of another agent configuration; use a new run folder "
            "(hydra.run.dir=...) or the same overrides"
        )
    stages.put("config", agent_cfg.to_dict())
    methods = list(cfg.methods)
    n_eval = int(cfg.eval.episodes)

    def evaluate(policy: Any, task: Mapping[str, Any], index: int | None) -> EvalResult:
        return run_eval(
            policy,
            str(task["name"]),
            n_episodes=n_eval,
            seed=seed,
            physics=task.get("physics") or None,
            task=index,
        )

    def stage_eval(key: str, fn: Callable[[], EvalResult]) -> EvalResult:
        if stages.done(key):
            return EvalResult.from_dict(stages.get(key))
        res = fn()
        stages.put(key, res.to_dict())
        print(f"[{key}] {res}")
        return res

    # 1. demonstrations (and experts)
    cache = _cache_dir(cfg)
    demos_s, info_s = get_demonstrations(
        source,
        _plain(cfg.demos.source_expert),
        n=int(cfg.demos.n_source),
        seed=seed,
        cache_dir=cache,
        out_dir=out,
    )
    demos_t, info_t = get_demonstrations(
        target,
        _plain(cfg.demos.target_expert),
        n=int(cfg.demos.n_target),
        seed=seed + 1,
        cache_dir=cache,
        out_dir=out,
    )
    results: dict[str, Any] = {}
    meta: dict[str, Any] = {
        "demos": {
            "source": {
                "n": len(demos_s),
                "success_rate": demos_s.success_rate,
                **{k: v for k, v in info_s.items() if k != "expert"},
            },
            "target": {
                "n": len(demos_t),
                "success_rate": demos_t.success_rate,
                **{k: v for k, v in info_t.items() if k != "expert"},
            },
        }
    }
    if METHOD_PPO in methods and ("expert" in info_s or stages.done("ppo/source")):
        ppo_res = stage_eval("ppo/source", lambda: evaluate(info_s["expert"], source, None))
        results[METHOD_PPO] = source_summary(ppo_res)

    # 2. DTAIL-GAN on the source task
    tb = str(out / "tensorboard")
    src_ckpt = ckpt_dir / "source.pt"
    budget = cfg.budget
    if src_ckpt.exists():
        agent = DTAILGAN.load(src_ckpt, config=agent_cfg, tensorboard_log=tb)
    else:
        agent = DTAILGAN(source, demos_s, config=agent_cfg, seed=seed, tensorboard_log=tb)
    agent.train(
        int(budget.source_timesteps),
        checkpoint_path=src_ckpt,
        checkpoint_every=int(cfg.checkpoint_every),
    )
    src_phase = agent.counters.phases["source"]
    before = stage_eval("dtail/source_before", lambda: evaluate(agent, source, 0))
    target_zero = stage_eval(
        "dtail/target_before", lambda: _zero_shot(src_ckpt, target, demos_t, evaluate)
    )
    agent.close()

    # 3. adaptation: the configured schedule (DTAIL-GAN) and `never` (DTAIL-GAN + fine-tuning)
    schedule_cfg = _plain(cfg.schedule)
    # (plain fine-tuning: no reviews and no distillation of the source policy)
    runs = []
    if METHOD_DTAIL in methods:
        runs.append((METHOD_DTAIL, "adapt", schedule_cfg, agent_cfg))
    if METHOD_DTAIL_FT in methods:
        ft_cfg = dataclasses.replace(agent_cfg, distill_weight=0.0)
        runs.append((METHOD_DTAIL_FT, "finetune", {"name": "never"}, ft_cfg))
    adapted: dict[str, Any] = {}
    for method, key, sched, run_cfg in runs:
        path = ckpt_dir / f"{key}.pt"
        if path.exists():
            a = DTAILGAN.load(path, config=run_cfg, tensorboard_log=f"{tb}/{key}")
        else:
            a = DTAILGAN.load(src_ckpt, config=agent_cfg, tensorboard_log=f"{tb}/{key}")
            a.config = run_cfg
        sched_params = {k: v for k, v in sched.items() if k != "name"}
        schedule = make_schedule(str(sched["name"]), seed=seed, **sched_params)
        a.adapt(
            target,
            demos_t,
            schedule=schedule,
            total_timesteps=int(budget.adapt_timesteps),
            checkpoint_path=path,
            checkpoint_every=int(cfg.checkpoint_every),
        )
        phase = a.counters.phases["adapt"]
        report = AdaptationReport(
            source_task=str(source["name"]),
            target_task=str(target["name"]),
            method=method,
            source_before=before,
            source_after=stage_eval(f"{key}/source_after", lambda a=a: evaluate(a, source, 0)),
            target_after=stage_eval(f"{key}/target_after", lambda a=a: evaluate(a, target, 1)),
            target_before=target_zero,
            wall_time_s=phase.wall_time_s,
            env_steps=phase.env_steps,
            source_env_steps=src_phase.env_steps,
            source_wall_time_s=src_phase.wall_time_s,
        )
        print(report)
        results[method] = {
            **method_summary(report),
            "schedule": sched,
            "reviews": (a.schedule_state or {}).get("reviews"),
        }
        adapted[method] = a

    # 4. PPO + fine-tuning (true reward, weights carried over)
    if METHOD_PPO_FT in methods:
        results[METHOD_PPO_FT] = _ppo_finetune(
            cfg,
            source,
            target,
            seed,
            ckpt_dir,
            before_key="ppo_ft",
            stage_eval=stage_eval,
            evaluate=evaluate,
        )

    # 5. files: result.json, results.md, plots
    main = adapted.get(METHOD_DTAIL) or next(iter(adapted.values()), None)
    if main is not None:
        history = [h for h in main.history]
        if history:
            plot_success_curves(
                history, out / "success_curves.png", title=f"{name}: success over training"
            )
        z_t = main.embed(np.concatenate([t.obs for t in demos_t])[:1000], task=1)
        z_s = main.embed(np.concatenate([t.obs for t in demos_s])[:1000], task=0)
        plot_embeddings_tsne(
            z_s,
            z_t,
            out / "embeddings_tsne.png",
            seed=seed,
            labels=(str(source["name"]), str(target["name"])),
        )
        meta["history"] = history
    for a in adapted.values():
        a.close()
    wall = time.perf_counter() - t_start
    env_steps = sum(
        int(m.get("env_steps", 0) or 0) for m in results.values() if isinstance(m, dict)
    )
    result = {"experiment": name, "seed": seed, "methods": results, **meta}
    write_result(
        out / "result.json",
        experiment=name,
        config=_plain(cfg),
        seeds=seed,
        metrics={"methods": results, **meta},
        wall_time_s=wall,
        env_steps=env_steps,
    )
    column = str(cfg.get("table_experiment") or name)  # which thesis-table column this fills
    rows = [_table_row(column, m, r) for m, r in results.items()]
    table = thesis_tables(rows)
    (out / "results.md").write_text(
        f"# {name} (seed {seed})\n\nWall time {wall:.0f} s on this machine.\n\n{table}\n"
    )
    print(table)
    print(f"results in {out}")
    result["wall_time_s"] = wall
    return result


def _zero_shot(
    checkpoint: Path,
    target: Mapping[str, Any],
    demos_t: Demonstrations,
    evaluate: Callable[..., Any],
) -> Any:
    """The source-trained agent on the target task before adaptation (a throwaway copy)."""
    from dtail.agents import DTAILGAN

    probe = DTAILGAN.load(checkpoint, verbose=0)
    probe._add_task(target, demos_t)
    res = evaluate(probe, target, 1)
    probe.close()
    return res


def _ppo_finetune(
    cfg: DictConfig,
    source: Mapping[str, Any],
    target: Mapping[str, Any],
    seed: int,
    ckpt_dir: Path,
    *,
    before_key: str,
    stage_eval: Callable[..., Any],
    evaluate: Callable[..., Any],
) -> dict[str, Any]:
    from dtail.baselines import PPOFineTune
    from dtail.eval import AdaptationReport, method_summary

    b = cfg.budget
    path = ckpt_dir / "ppo_finetune_source.zip"
    ckpt_dir.mkdir(parents=True, exist_ok=True)
    hyper = _plain(cfg.get("ppo_finetune")) or None
    if path.exists():
        model = PPOFineTune.load(path)
    else:
        model = PPOFineTune(
            str(source["name"]),
            str(target["name"]),
            seed=seed,
            hyperparams=hyper,
            source_physics=source.get("physics") or None,
            target_physics=target.get("physics") or None,
        )
        model.train_source(int(b.ppo_source_timesteps))
        model.save(path)
    src_before = stage_eval(f"{before_key}/source_before", lambda: evaluate(model, source, 0))
    t_path = ckpt_dir / "ppo_finetune_target.zip"
    if t_path.exists():
        model = PPOFineTune.load(t_path)
    else:
        model.train_target(int(b.ppo_target_timesteps))
        model.save(t_path)
    report = AdaptationReport(
        source_task=str(source["name"]),
        target_task=str(target["name"]),
        method=METHOD_PPO_FT,
        source_before=src_before,
        source_after=stage_eval(f"{before_key}/source_after", lambda: evaluate(model, source, 0)),
        target_after=stage_eval(f"{before_key}/target_after", lambda: evaluate(model, target, 1)),
        wall_time_s=float(model.records["target"].wall_time_s),
        env_steps=int(model.records["target"].env_steps),
        source_env_steps=int(model.records["source"].env_steps),
        source_wall_time_s=float(model.records["source"].wall_time_s),
    )
    print(report)
    return method_summary(report)


def _table_row(experiment: str, method: str, entry: Mapping[str, Any]) -> dict[str, Any]:
    row: dict[str, Any] = {"experiment": experiment, "method": method}
    if "source" in entry:
        row["source_before"] = 100 * entry["source"]["success_rate"]
        return row
    row["source_before"] = 100 * entry["source_before"]["success_rate"]
    row["target_after"] = 100 * entry["target_after"]["success_rate"]
    row["deterioration_pp"] = entry["deterioration_pp"]
    row["seconds_per_10k_steps"] = entry.get("seconds_per_10k_steps")
    return row
