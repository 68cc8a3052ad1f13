"""The chapter-5 experiment pipeline, from `pip install` to a results table:

  experts → demonstrations → every method asked for (`METHOD_RUNNERS`: DTAIL-GAN with our
  settings and with the thesis's, their fine-tuning baseline, GAIL + fine-tuning, BC per
  task / fine-tuned / joint, PPO and PPO + fine-tuning on the true reward) → evaluation
  (100 deterministic episodes on held-out seeds) → result.json, results.md, plots.

Every stage checkpoints into the run folder; running the same command with the same run
folder (`hydra.run.dir=...`) resumes where it stopped. A finished stage records its
evaluations in `stages.json` and is not run again. The folder is locked while a run uses it,
and `stages.json` holds the run's config fingerprint: a rerun with other settings is refused
(naming the keys) unless `resume=false` starts it over (`dtail.run_folder`,
docs/reliability.md).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import sys
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from dtail._io import atomic_write
from dtail.data import Demonstrations, from_minari, load_demos, save_demos
from dtail.eval.tables import entry_label
from dtail.run_folder import StageRecord, open_run_folder, resume_flag

__all__ = ["DTAIL_OWNED", "METHOD_RUNNERS", "get_demonstrations", "run_dtail_experiment"]

#: What the `dtail` job writes in its run folder (globs): removed by ``resume=false``.
DTAIL_OWNED: tuple[str, ...] = (
    "stages.json",
    "checkpoints",
    "tensorboard",
    "result.json",
    "results.md",
    "success_curves.png",
    "embeddings_tsne.png",
    "expert-*",
)

METHOD_DTAIL = "DTAIL-GAN"
METHOD_DTAIL_THESIS = "DTAIL-GAN (thesis)"
METHOD_DTAIL_FT = "DTAIL-GAN + fine-tuning"
METHOD_GAIL_FT = "GAIL + fine-tuning"
METHOD_BC = "BC"
METHOD_BC_FT = "BC + fine-tuning"
METHOD_BC_JOINT = "BC (joint)"
METHOD_PPO_FT = "PPO + fine-tuning"
METHOD_PPO = "PPO"


def _plain(node: Any) -> Any:
    return OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else node


def _cache_dir(cfg: DictConfig) -> Path:
    given = cfg.demos.get("cache_dir")
    if given:
        return Path(str(given)).expanduser()
    return Path(os.environ.get("DTAIL_CACHE", "~/.cache/dtail")).expanduser() / "demos"


def _settings_suffix(task: Mapping[str, Any], spec: Mapping[str, Any]) -> str:
    """``""`` for an expert of the default settings, else ``"-<hash>"`` of the settings
    that change it (physics, budget, hyperparameters, MPC parameters), so that cached
    demonstrations and saved experts of other settings are never taken for these."""
    extras = {
        "physics": task.get("physics") or None,
        **{k: spec.get(k) for k in ("total_timesteps", "hyperparams", "params")},
    }
    extras = {k: v for k, v in extras.items() if v not in (None, {}, [])}
    if not extras:
        return ""
    text = json.dumps(extras, sort_keys=True, default=str)
    return "-" + hashlib.sha256(text.encode("utf-8")).hexdigest()[:10]


def _saved_expert(*paths: Path) -> tuple[Any, Path] | None:
    """The first readable expert of `paths` (the run folder's, then the cache's) and its
    path, or None when none is there; an unreadable one is said so and skipped."""
    from dtail.experts import load_expert

    for path in paths:
        if path.exists():
            try:
                return load_expert(path), path
            except (OSError, ValueError) as e:
                print(f"dtail: not using the saved expert {path}: {e}", file=sys.stderr)
    return None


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

    `spec`: `{"kind": "ppo" | "trpo" | "sac" | "scripted" | "mpc" | "adroit" | "minari" | "file",
    "path": ..., "total_timesteps": ..., "hyperparams": {...}}`.

    Collected demonstrations are cached in `cache_dir` under a name that encodes the task,
    the expert kind, `seed`, `n` and (when not the defaults) the settings they depend on. A
    trained expert is saved in `out_dir` (``expert-<task>-<kind>-seed<seed>[-<hash>].zip``)
    and a copy in `cache_dir/experts/` under the same name. It is loaded from the run folder
    when the run is repeated (e.g. after the collection failed), else from the cache (a new
    run folder, or another `n`), and trained again only when neither has it; so a new run
    folder over cached demonstrations still has its expert (the PPO rows).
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
    suffix = _settings_suffix(task, spec)
    cache = cache_dir / f"{name}-{kind}-seed{seed}-n{n}{suffix}.npz"
    saved = out_dir / f"expert-{name}-{kind}-seed{seed}{suffix}.zip"
    kept = cache_dir / "experts" / saved.name
    trained = kind in ("ppo", "trpo", "sac")
    if cache.exists():
        info["cache"] = str(cache)
        if trained:
            found = _saved_expert(saved, kept)
            if found is not None:
                info["expert"], path = found
                info["expert_source"], info["expert_path"] = "loaded", str(path)
        return load_demos(cache), info
    from dtail.experts import collect_demos

    t0 = time.perf_counter()
    if kind == "scripted":
        from dtail.experts import scripted_expert

        expert: Any = scripted_expert(name)
    elif kind == "mpc":
        from dtail.experts.mpc import mpc_expert

        expert = mpc_expert(name, seed=seed, **(spec.get("params") or {}))
    elif kind == "adroit":
        from dtail.experts.adroit import adroit_expert

        expert = adroit_expert(name, seed=seed, **(spec.get("params") or {}))
    else:
        from dtail.experts import save_expert, train_expert

        found = _saved_expert(saved, kept)
        if found is None:
            expert = train_expert(
                name,
                algo=kind,
                total_timesteps=spec.get("total_timesteps"),
                seed=seed,
                physics=physics,
                hyperparams=spec.get("hyperparams") or None,
                save_path=saved,
                progress_bar=True,
            )
            save_expert(expert, kept)
            info["expert_source"], info["expert_path"] = "trained", str(saved)
        else:
            expert, path = found
            info["expert_source"], info["expert_path"] = "loaded", str(path)
    info["expert_seconds"] = time.perf_counter() - t0
    demos = collect_demos(expert, name, n=n, seed=seed, physics=physics, progress=False)
    cache.parent.mkdir(parents=True, exist_ok=True)
    save_demos(demos, cache)
    info["cache"] = str(cache)
    if trained:  # the PPO row: a trained expert, never a scripted or planning one
        info["expert"] = expert
    return demos, info


def _agent_settings(cfg: DictConfig, node: str) -> dict[str, Any]:
    """An agent row's config node as a plain dict (interpolations resolved)."""
    return dict(_plain(cfg.get(node)) or {})


class _Run:
    """What every method of one chapter-5 run shares: config, demonstrations, evaluation,
    the stage record, checkpoints."""

    demos_s: Demonstrations
    demos_t: Demonstrations
    info_s: dict[str, Any]
    info_t: dict[str, Any]

    def __init__(self, cfg: DictConfig, out: Path, stages: StageRecord) -> None:
        from dtail.eval import EvalResult
        from dtail.eval import evaluate as run_eval

        self.cfg, self.out, self.stages = cfg, out, stages
        self.seed = int(cfg.seed)
        self.source, self.target = _plain(cfg.source), _plain(cfg.target)
        self.ckpt_dir = out / "checkpoints"
        self.tb = str(out / "tensorboard")
        self.n_eval = int(cfg.eval.episodes)
        self._run_eval, self._result_cls = run_eval, EvalResult
        self.sources: dict[str, tuple[Path, Any, Any, Any]] = {}
        self.adapted: dict[str, Any] = {}

    def evaluate(self, policy: Any, task: Mapping[str, Any], index: int | None) -> Any:
        return self._run_eval(
            policy,
            str(task["name"]),
            n_episodes=self.n_eval,
            seed=self.seed,
            physics=task.get("physics") or None,
            task=index,
        )

    def stage_eval(self, key: str, fn: Callable[[], Any]) -> Any:
        if self.stages.done(key):
            return self._result_cls.from_dict(self.stages.get(key))
        res = fn()
        self.stages.put(key, res.to_dict())
        print(f"[{key}] {res}")
        return res

    def report(self, method: str, **kw: Any) -> dict[str, Any]:
        from dtail.eval import AdaptationReport, method_summary

        report = AdaptationReport(
            source_task=str(self.source["name"]),
            target_task=str(self.target["name"]),
            method=method,
            **kw,
        )
        print(report)
        return method_summary(report)


def run_dtail_experiment(cfg: DictConfig) -> dict[str, Any]:
    """The `dtail` job (see the module docstring). Returns the result dict it writes.

    Raises:
        SystemExit: unknown methods; the run folder in use by another run
            (`dtail.run_folder.RunFolderInUse`) or holding a run of other settings
            (`dtail.run_folder.ConfigMismatch`, naming the keys; ``resume=false`` starts
            over).
    """
    from dtail.agents import DTAILGANConfig, GAILConfig

    t_start = time.perf_counter()
    out = Path(str(cfg.output_dir))
    methods = list(cfg.methods)
    unknown = [m for m in methods if m not in METHOD_RUNNERS]
    if unknown:
        raise SystemExit(f"dtail: unknown methods {unknown}; known: {list(METHOD_RUNNERS)}")
    resume = resume_flag(cfg)
    configs = {  # validates the agents' settings before anything is written
        "agent": DTAILGANConfig.from_dict(_agent_settings(cfg, "agent")).to_dict(),
        "thesis_agent": DTAILGANConfig.from_dict(_agent_settings(cfg, "thesis_agent")).to_dict(),
        "gail_agent": GAILConfig.from_dict(_agent_settings(cfg, "gail_agent")).to_dict(),
        "bc": _plain(cfg.get("bc")),
    }
    with open_run_folder(
        out,
        job="dtail",
        cfg=cfg,
        owned=DTAIL_OWNED,
        resume=resume,
        legacy_config=lambda old: _same_agent_settings(old, configs),  # agents' only
        ignore=("methods",),  # every method keeps its own stages: rows may be added later
    ) as stages:
        if cfg.get("torch_threads"):
            torch.set_num_threads(int(cfg.torch_threads))
        return _run_dtail(cfg, out, stages, methods, t_start)


def _same_agent_settings(old: Any, configs: Mapping[str, Any]) -> bool:
    """Whether a record of an older dtail (the agents' settings only) matches `configs`:
    fields added since (e.g. `device`) count as their defaults."""
    from dtail.agents import DTAILGANConfig, GAILConfig

    if not isinstance(old, Mapping) or set(old) != set(configs):
        return False
    kinds = {"agent": DTAILGANConfig, "thesis_agent": DTAILGANConfig, "gail_agent": GAILConfig}
    try:
        filled = {k: kinds[k].from_dict(v).to_dict() if k in kinds else v for k, v in old.items()}
    except (TypeError, ValueError):
        return False
    return filled == dict(configs)


def _run_dtail(
    cfg: DictConfig, out: Path, stages: StageRecord, methods: list[str], t_start: float
) -> dict[str, Any]:
    """The `dtail` job's work, in its locked run folder."""
    from dtail.eval import plot_embeddings_tsne, plot_success_curves, thesis_tables, write_result

    name = str(cfg.experiment_name)
    run = _Run(cfg, out, stages)

    # 1. demonstrations (and experts)
    cache = _cache_dir(cfg)
    run.demos_s, run.info_s = get_demonstrations(
        run.source,
        _plain(cfg.demos.source_expert),
        n=int(cfg.demos.n_source),
        seed=run.seed,
        cache_dir=cache,
        out_dir=out,
    )
    run.demos_t, run.info_t = get_demonstrations(
        run.target,
        _plain(cfg.demos.target_expert),
        n=int(cfg.demos.n_target),
        seed=run.seed + 1,
        cache_dir=cache,
        out_dir=out,
    )
    meta: dict[str, Any] = {
        "demos": {
            role: {
                "n": len(d),
                "success_rate": d.success_rate,
                **{k: v for k, v in info.items() if k != "expert"},
            }
            for role, d, info in (
                ("source", run.demos_s, run.info_s),
                ("target", run.demos_t, run.info_t),
            )
        }
    }

    # 2. every method, in the order asked
    results: dict[str, Any] = {}
    for method in methods:
        entry = METHOD_RUNNERS[method](run)
        if entry is not None:  # a sweep point's rows are "<method> [<variant>]"
            results[entry_label(method, entry, cfg.get("variant"))] = entry

    # 3. files: result.json, results.md, plots
    main = run.adapted.get(METHOD_DTAIL) or next(iter(run.adapted.values()), None)
    if main is not None:
        history = list(main.history)
        if history:
            plot_success_curves(
                history, out / "success_curves.png", title=f"{name}: success over training"
            )
        z_t = main.embed(np.concatenate([t.obs for t in run.demos_t])[:1000], task=1)
        z_s = main.embed(np.concatenate([t.obs for t in run.demos_s])[:1000], task=0)
        plot_embeddings_tsne(
            z_s,
            z_t,
            out / "embeddings_tsne.png",
            seed=run.seed,
            labels=(str(run.source["name"]), str(run.target["name"])),
        )
        meta["history"] = history
    for a in run.adapted.values():
        a.close()
    wall = time.perf_counter() - t_start
    env_steps = sum(
        int(m.get("env_steps", 0) or 0) for m in results.values() if isinstance(m, dict)
    )
    result = {"experiment": name, "seed": run.seed, "methods": results, **meta}
    write_result(
        out / "result.json",
        experiment=name,
        config=_plain(cfg),
        seeds=run.seed,
        metrics={"methods": results, **meta},
        wall_time_s=wall,
        env_steps=env_steps,
    )
    column = str(cfg.get("table_experiment") or name)  # which thesis-table column this fills
    rows = [_table_row(column, m, r) for m, r in results.items()]
    table = thesis_tables(rows)
    text = (
        f"# {name} (seed {run.seed})\n\nWall time {wall:.0f} s on this machine; "
        f"{_episodes_text(results, run.n_eval)}.\n\n{table}\n"
    )
    atomic_write(out / "results.md", lambda f: f.write(text.encode("utf-8")))
    print(table)
    print(f"results in {out}")
    result["wall_time_s"] = wall
    return result


# -- the methods ------------------------------------------------------------------------


def _dtail_source(run: _Run, preset: str) -> tuple[Path, Any, Any, Any]:
    """DTAIL-GAN trained on the source task with a preset ("agent" ours, "thesis_agent"):
    (checkpoint, agent config, source success before adaptation, target zero-shot)."""
    if preset in run.sources:
        return run.sources[preset]
    from dtail.agents import DTAILGAN, DTAILGANConfig

    key = "dtail" if preset == "agent" else "dtail_thesis"
    agent_cfg = DTAILGANConfig.from_dict(_agent_settings(run.cfg, preset))
    path = run.ckpt_dir / f"{'source' if preset == 'agent' else 'source_thesis'}.pt"
    tb = f"{run.tb}/{key}"
    if path.exists():
        agent = DTAILGAN.load(path, config=agent_cfg, tensorboard_log=tb)
    else:
        agent = DTAILGAN(
            run.source, run.demos_s, config=agent_cfg, seed=run.seed, tensorboard_log=tb
        )
    agent.train(
        int(run.cfg.budget.source_timesteps),
        checkpoint_path=path,
        checkpoint_every=int(run.cfg.checkpoint_every),
    )
    before = run.stage_eval(f"{key}/source_before", lambda: run.evaluate(agent, run.source, 0))
    zero = run.stage_eval(
        f"{key}/target_before",
        lambda: _zero_shot(path, run.target, run.demos_t, run.evaluate),
    )
    agent.close()
    run.sources[preset] = (path, agent_cfg, before, zero)
    return run.sources[preset]


def _dtail_adapt(run: _Run, method: str, preset: str, finetune: bool) -> dict[str, Any]:
    """Adaptation from the preset's source checkpoint: the configured schedule, or plain
    fine-tuning (`never`, no distillation)."""
    from dtail.adaptation import make_schedule
    from dtail.agents import DTAILGAN

    src_path, agent_cfg, before, zero = _dtail_source(run, preset)
    key = {"DTAIL-GAN": "adapt", "DTAIL-GAN (thesis)": "adapt_thesis"}.get(method, "finetune")
    sched = {"name": "never"} if finetune else _plain(run.cfg.schedule)
    run_cfg = dataclasses.replace(agent_cfg, distill_weight=0.0) if finetune else agent_cfg
    path = run.ckpt_dir / f"{key}.pt"
    tb = f"{run.tb}/{key}"
    if path.exists():
        a = DTAILGAN.load(path, config=run_cfg, tensorboard_log=tb)
    else:
        a = DTAILGAN.load(src_path, config=agent_cfg, tensorboard_log=tb)
        a.config = run_cfg
    params = {k: v for k, v in sched.items() if k != "name"}
    a.adapt(
        run.target,
        run.demos_t,
        schedule=make_schedule(str(sched["name"]), seed=run.seed, **params),
        total_timesteps=int(run.cfg.budget.adapt_timesteps),
        checkpoint_path=path,
        checkpoint_every=int(run.cfg.checkpoint_every),
    )
    phase, src_phase = a.counters.phases["adapt"], a.counters.phases["source"]
    entry = run.report(
        method,
        source_before=before,
        source_after=run.stage_eval(f"{key}/source_after", lambda: run.evaluate(a, run.source, 0)),
        target_after=run.stage_eval(f"{key}/target_after", lambda: run.evaluate(a, run.target, 1)),
        target_before=zero,
        wall_time_s=phase.wall_time_s,
        env_steps=phase.env_steps,
        source_env_steps=src_phase.env_steps,
        source_wall_time_s=src_phase.wall_time_s,
    )
    run.adapted[method] = a
    return {
        **entry,
        "schedule": sched,
        "reviews": (a.schedule_state or {}).get("reviews"),
        "selection": run_cfg.selection,
    }


def _gail_finetune(run: _Run) -> dict[str, Any]:
    """GAIL on the source task, then fine-tuned on the target (same network, no review)."""
    from dtail.agents import GAIL, GAILConfig

    gail_cfg = GAILConfig.from_dict(_agent_settings(run.cfg, "gail_agent"))
    budget, every = run.cfg.budget, int(run.cfg.checkpoint_every)
    src_path, ft_path = run.ckpt_dir / "gail_source.pt", run.ckpt_dir / "gail_finetune.pt"
    tb = f"{run.tb}/gail"
    if ft_path.exists():
        g = GAIL.load(ft_path, config=gail_cfg, tensorboard_log=tb)
    elif src_path.exists():
        g = GAIL.load(src_path, config=gail_cfg, tensorboard_log=tb)
    else:
        g = GAIL(run.source, run.demos_s, config=gail_cfg, seed=run.seed, tensorboard_log=tb)
    if len(g.tasks) == 1:
        g.train(int(budget.source_timesteps), checkpoint_path=src_path, checkpoint_every=every)
    before = run.stage_eval("gail/source_before", lambda: run.evaluate(g, run.source, 0))
    g.finetune(
        run.target,
        run.demos_t,
        total_timesteps=int(budget.adapt_timesteps),
        checkpoint_path=ft_path,
        checkpoint_every=every,
    )
    p, src = g.counters.phases["finetune"], g.counters.phases["train"]
    entry = run.report(
        "GAIL + fine-tuning",
        source_before=before,
        source_after=run.stage_eval("gail/source_after", lambda: run.evaluate(g, run.source, 0)),
        target_after=run.stage_eval("gail/target_after", lambda: run.evaluate(g, run.target, 1)),
        wall_time_s=p.wall_time_s,
        env_steps=p.env_steps,
        source_env_steps=src.env_steps,
        source_wall_time_s=src.wall_time_s,
    )
    g.close()
    return {**entry, "selection": gail_cfg.selection}


def _bc_model(run: _Run, key: str, fit: Callable[[], Any]) -> Any:
    """A BC model of the run: loaded from its checkpoint, or fitted and saved."""
    from dtail.baselines import BC

    path = run.ckpt_dir / f"{key}.pt"
    if path.exists():
        return BC.load(path)
    model = fit()
    model.save(path)
    return model


def _bc_rows(run: _Run, method: str) -> dict[str, Any]:
    """BC per task ("BC"), BC then fine-tuned on the target ("BC + fine-tuning"), BC on both
    tasks' demonstrations jointly ("BC (joint)")."""
    from dtail.baselines import BC

    epochs = int(run.cfg.bc.epochs)
    bc_cfg = _plain(run.cfg.bc.get("config")) or {}
    seed = run.seed

    def source_only() -> Any:
        return BC(run.source, run.demos_s, config=bc_cfg, seed=seed).train(epochs)

    if method == "BC":
        src = _bc_model(run, "bc_source", source_only)
        tgt = _bc_model(
            run,
            "bc_target",
            lambda: BC(run.target, run.demos_t, config=bc_cfg, seed=seed).train(epochs),
        )
        before = run.stage_eval("bc/source_before", lambda: run.evaluate(src, run.source, 0))
        after, target = (
            before,
            run.stage_eval("bc/target_after", lambda: run.evaluate(tgt, run.target, 0)),
        )
        key, wall = "bc", tgt.wall_time_s
    elif method == "BC + fine-tuning":
        src = _bc_model(run, "bc_source", source_only)
        before = run.stage_eval("bc/source_before", lambda: run.evaluate(src, run.source, 0))

        def finetune() -> Any:
            m = BC.load(run.ckpt_dir / "bc_source.pt")
            return m.finetune(run.target, run.demos_t, epochs=epochs)

        ft = _bc_model(run, "bc_finetune", finetune)
        after = run.stage_eval("bc_ft/source_after", lambda: run.evaluate(ft, run.source, 0))
        target = run.stage_eval("bc_ft/target_after", lambda: run.evaluate(ft, run.target, 1))
        key, wall = "bc_ft", ft.wall_time_s - src.wall_time_s
    else:

        def joint() -> Any:
            m = BC(run.source, run.demos_s, config=bc_cfg, seed=seed)
            m.add_task(run.target, run.demos_t)
            return m.train(epochs)

        j = _bc_model(run, "bc_joint", joint)
        before = after = run.stage_eval("bc_joint/source", lambda: run.evaluate(j, run.source, 0))
        target = run.stage_eval("bc_joint/target_after", lambda: run.evaluate(j, run.target, 1))
        key, wall = "bc_joint", j.wall_time_s
    entry = run.report(
        method,
        source_before=before,
        source_after=after,
        target_after=target,
        wall_time_s=wall,
        env_steps=0,
    )
    return {**entry, "epochs": epochs, "bc_config": bc_cfg, "stage": key}


def _ppo_source(run: _Run) -> dict[str, Any] | None:
    """The PPO expert on the source task (the upper bound of Table 5.3)."""
    from dtail.eval import source_summary

    if "expert" not in run.info_s and not run.stages.done("ppo/source"):
        return None  # no trained expert (cached demonstrations, a scripted one): no PPO row
    res = run.stage_eval("ppo/source", lambda: run.evaluate(run.info_s["expert"], run.source, None))
    return source_summary(res)


METHOD_RUNNERS: dict[str, Callable[[_Run], dict[str, Any] | None]] = {
    METHOD_PPO: _ppo_source,
    METHOD_DTAIL: lambda run: _dtail_adapt(run, METHOD_DTAIL, "agent", finetune=False),
    METHOD_DTAIL_THESIS: lambda run: _dtail_adapt(
        run, METHOD_DTAIL_THESIS, "thesis_agent", finetune=False
    ),
    METHOD_DTAIL_FT: lambda run: _dtail_adapt(run, METHOD_DTAIL_FT, "agent", finetune=True),
    METHOD_GAIL_FT: _gail_finetune,
    METHOD_BC: lambda run: _bc_rows(run, METHOD_BC),
    METHOD_BC_FT: lambda run: _bc_rows(run, METHOD_BC_FT),
    METHOD_BC_JOINT: lambda run: _bc_rows(run, METHOD_BC_JOINT),
    METHOD_PPO_FT: lambda run: _ppo_finetune(run),
}
"""Method (a row of Tables 5.3–5.6) → the function that runs it and returns its entry."""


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


def _ppo_finetune(run: _Run) -> dict[str, Any]:
    """PPO on the source task's true reward, fine-tuned on the target's (weights carried)."""
    from dtail.baselines import PPOFineTune

    cfg, source, target = run.cfg, run.source, run.target
    b = cfg.budget
    path = run.ckpt_dir / "ppo_finetune_source.zip"
    run.ckpt_dir.mkdir(parents=True, exist_ok=True)
    hyper = _plain(cfg.get("ppo_finetune")) or None
    if path.exists():
        model = PPOFineTune.load(path)
    else:
        model = PPOFineTune(
            str(source["name"]),
            str(target["name"]),
            seed=run.seed,
            hyperparams=hyper,
            source_physics=source.get("physics") or None,
            target_physics=target.get("physics") or None,
        )
        model.train_source(int(b.ppo_source_timesteps))
        model.save(path)
    src_before = run.stage_eval("ppo_ft/source_before", lambda: run.evaluate(model, source, 0))
    t_path = run.ckpt_dir / "ppo_finetune_target.zip"
    if t_path.exists():
        model = PPOFineTune.load(t_path)
    else:
        model.train_target(int(b.ppo_target_timesteps))
        model.save(t_path)
    return run.report(
        METHOD_PPO_FT,
        source_before=src_before,
        source_after=run.stage_eval("ppo_ft/source_after", lambda: run.evaluate(model, source, 0)),
        target_after=run.stage_eval("ppo_ft/target_after", lambda: run.evaluate(model, target, 1)),
        wall_time_s=float(model.records["target"].wall_time_s),
        env_steps=int(model.records["target"].env_steps),
        source_env_steps=int(model.records["source"].env_steps),
        source_wall_time_s=float(model.records["source"].wall_time_s),
    )


def _episode_counts(node: Any, found: set[int]) -> set[int]:
    """Every ``n_episodes`` of the evaluations under `node` (an entry of result.json)."""
    if isinstance(node, Mapping):
        if isinstance(node.get("n_episodes"), int):
            found.add(int(node["n_episodes"]))
        for value in node.values():
            _episode_counts(value, found)
    elif isinstance(node, list | tuple):
        for value in node:
            _episode_counts(value, found)
    return found


def _episodes_text(results: Mapping[str, Any], configured: int) -> str:
    """How many evaluation episodes the numbers of `results` come from, as they record it."""
    counts = sorted(_episode_counts(results, set())) or [configured]
    if len(counts) == 1:
        return f"{counts[0]} deterministic evaluation episodes per method and task"
    return (
        "deterministic evaluation episodes per method and task: "
        + ", ".join(map(str, counts))
        + " (they differ between rows; result.json: n_episodes of each)"
    )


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
