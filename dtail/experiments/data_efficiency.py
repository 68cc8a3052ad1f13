"""Where the adversarial part earns its keep: source and target success against the number
of demonstrations, full and subsampled (every k-th transition kept, as in the GAIL paper),
for BC, GAIL and DTAIL-GAN with our settings and the thesis's.

    dtail experiment=data_efficiency                 # Pendulum → CartPole
    dtail experiment=data_efficiency_window          # WindowOpen → WindowClose

For each seed, each number of demonstrations n and each subsampling k (a task uses at most
`demos.n_source` / `demos.n_target` demonstrations — 30 / 15 in the chapter-5 protocol,
whose cached demonstrations this reuses):
- BC: one network per task, fitted to the first n demonstrations of the task;
- GAIL: one agent per task on the same demonstrations;
- DTAIL-GAN, DTAIL-GAN (thesis): source training, then adaptation to the target (the
  configured schedule); the source success is measured after adaptation.
Success rates come from `eval.episodes` deterministic episodes on held-out seeds. With
`adversarial_where_bc_below` set, the adversarial methods run only where BC falls below it
on a task (the settings where the goal "BC + 20 pp" applies), and say so in the result.
Writes result.json, results.md (one table per task) and data_efficiency.png. A multirun
with one seed per job (`data_efficiency.seeds=[0],[1],[2]`) is merged into one table by
`python -m dtail.experiments.data_efficiency <multirun folder>`.

Each finished setting (seed, n, k) is recorded in the run folder's `stages.json`, so a rerun
of the same command in the same folder resumes after the last finished setting. The folder
is locked while the job runs and records the config's fingerprint (`dtail.run_folder`): a
rerun with other settings is refused, naming the keys that differ, unless `resume=false`
starts it over.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from dtail._io import atomic_write
from dtail.data import Demonstrations
from dtail.run_folder import StageRecord, open_run_folder, resume_flag

__all__ = ["DATA_EFFICIENCY_OWNED", "METHODS", "merge", "run_data_efficiency", "subsample"]

METHODS = ("BC", "GAIL", "DTAIL-GAN", "DTAIL-GAN (thesis)")

#: What the job writes in its run folder (globs): removed by ``resume=false``.
DATA_EFFICIENCY_OWNED: tuple[str, ...] = (
    "stages.json",
    "result.json",
    "results.md",
    "data_efficiency.png",
    "expert-*",
)


def subsample(demos: Demonstrations, every: int, *, seed: int) -> Demonstrations:
    """Every `every`-th transition of each trajectory, from a random offset (the GAIL
    paper's subsampling). The kept pairs (s_t, a_t) are exact; each trajectory's last
    observation stands in for the next state of its last kept pair."""
    if isinstance(every, bool) or not isinstance(every, int) or every < 1:
        raise ValueError(f"every must be a positive int, got {every!r}")
    if every == 1:
        return demos
    rng = np.random.default_rng(seed)
    out = []
    for traj in demos:
        start = int(rng.integers(0, min(every, len(traj))))
        idx = np.arange(start, len(traj), every)
        out.append(
            replace(
                traj,
                obs=np.concatenate([traj.obs[idx], traj.obs[-1:]]),
                acts=traj.acts[idx],
                rews=None if traj.rews is None else traj.rews[idx],
                infos=tuple(traj.infos[i] for i in idx) if traj.infos else (),
            )
        )
    return demos._with(out)


def _plain(node: Any) -> Any:
    return OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else node


def run_data_efficiency(cfg: DictConfig) -> dict[str, Any]:
    """The `data_efficiency` job (see the module docstring).

    Raises:
        SystemExit: bad settings; the run folder in use by another run
            (`dtail.run_folder.RunFolderInUse`) or holding a run of other settings
            (`dtail.run_folder.ConfigMismatch`, naming the keys; ``resume=false`` starts
            over).
    """
    t_start = time.perf_counter()
    out = Path(str(cfg.output_dir))
    de = cfg.data_efficiency
    methods = list(de.methods)
    unknown = sorted(set(methods) - set(METHODS))
    if unknown:
        raise SystemExit(f"dtail: unknown data-efficiency methods {unknown}; known: {METHODS}")
    n_list = [int(n) for n in de.n_demos]
    every_list = [int(k) for k in de.subsample]
    if not n_list or min(n_list) < 1 or not every_list or min(every_list) < 1:
        raise SystemExit("dtail: data_efficiency.n_demos and .subsample need positive ints")
    resume = resume_flag(cfg)
    with open_run_folder(
        out, job="data_efficiency", cfg=cfg, owned=DATA_EFFICIENCY_OWNED, resume=resume
    ) as stages:
        if cfg.get("torch_threads"):
            torch.set_num_threads(int(cfg.torch_threads))
        return _run(cfg, out, stages, methods, n_list, every_list, t_start)


def _run(
    cfg: DictConfig,
    out: Path,
    stages: StageRecord,
    methods: list[str],
    n_list: list[int],
    every_list: list[int],
    t_start: float,
) -> dict[str, Any]:
    """The job's work, in its locked run folder."""
    from dtail.adaptation import make_schedule
    from dtail.agents import DTAILGAN, GAIL
    from dtail.baselines import BC
    from dtail.eval import evaluate, write_result
    from dtail.pipeline import _cache_dir, get_demonstrations

    de = cfg.data_efficiency
    threshold = de.get("adversarial_where_bc_below")
    seeds = [int(s) for s in de.seeds]
    source, target = _plain(cfg.source), _plain(cfg.target)
    n_eval = int(cfg.eval.episodes)
    budget = cfg.budget
    cache = _cache_dir(cfg)

    def success(policy: Any, task: Mapping[str, Any], index: int, seed: int) -> float:
        return evaluate(
            policy,
            str(task["name"]),
            n_episodes=n_eval,
            seed=seed,
            physics=task.get("physics") or None,
            task=index,
        ).success_rate

    records: list[dict[str, Any]] = []
    for seed in seeds:
        full: dict[str, Demonstrations] = {}
        for n in n_list:
            for every in every_list:
                key = f"setting/seed={seed}/n={n}/every={every}"
                if stages.done(key):  # finished by an earlier run of this folder
                    records += stages.get(key)
                    continue
                if not full:  # the chapter-5 run's collection (cached), of which the first n
                    for role, task, spec, offset, most in (
                        ("source", source, cfg.demos.source_expert, 0, int(cfg.demos.n_source)),
                        ("target", target, cfg.demos.target_expert, 1, int(cfg.demos.n_target)),
                    ):
                        full[role], _ = get_demonstrations(
                            task,
                            _plain(spec),
                            n=most,
                            seed=seed + offset,
                            cache_dir=cache,
                            out_dir=out,
                        )
                demos = {
                    r: subsample(full[r][:n], every, seed=seed * 31 + n)
                    for r in ("source", "target")
                }
                first = len(records)
                setting = {"seed": seed, "n_demos": n, "subsample": every, "eval_episodes": n_eval}
                bc_cfg = _plain(cfg.bc.get("config")) or {}
                bc_score = {}
                for role, task in (("source", source), ("target", target)):
                    t0 = time.perf_counter()
                    bc = BC(task, demos[role], config=bc_cfg, seed=seed).train(int(cfg.bc.epochs))
                    bc_score[role] = success(bc, task, 0, seed)
                    records.append(
                        {
                            **setting,
                            "method": "BC",
                            "task": role,
                            "demos_used": len(demos[role]),
                            "success": bc_score[role],
                            "wall_time_s": time.perf_counter() - t0,
                        }
                    )
                adversarial = threshold is None or min(bc_score.values()) < float(threshold)
                if not adversarial:
                    stages.put(key, records[first:])
                    continue
                if "GAIL" in methods:
                    for role, task in (("source", source), ("target", target)):
                        t0 = time.perf_counter()
                        gcfg = dict(_plain(cfg.gail_agent))
                        if role == "target" and gcfg.get("target_gamma") is not None:
                            gcfg["gamma"] = gcfg["target_gamma"]
                        g = GAIL(task, demos[role], config=gcfg, seed=seed, verbose=0)
                        g.train(int(budget.source_timesteps))
                        records.append(
                            {
                                **setting,
                                "method": "GAIL",
                                "task": role,
                                "demos_used": len(demos[role]),
                                "success": success(g, task, 0, seed),
                                "wall_time_s": time.perf_counter() - t0,
                            }
                        )
                        g.close()
                for method, node in (
                    ("DTAIL-GAN", "agent"),
                    ("DTAIL-GAN (thesis)", "thesis_agent"),
                ):
                    if method not in methods:
                        continue
                    t0 = time.perf_counter()
                    a = DTAILGAN(
                        source, demos["source"], config=_plain(cfg.get(node)), seed=seed, verbose=0
                    )
                    a.train(int(budget.source_timesteps))
                    sched = dict(_plain(cfg.schedule))
                    name = str(sched.pop("name"))
                    a.adapt(
                        target,
                        demos["target"],
                        schedule=make_schedule(name, seed=seed, **sched),
                        total_timesteps=int(budget.adapt_timesteps),
                    )
                    wall = time.perf_counter() - t0
                    for role, task, index in (("source", source, 0), ("target", target, 1)):
                        records.append(
                            {
                                **setting,
                                "method": method,
                                "task": role,
                                "demos_used": len(demos[role]),
                                "success": success(a, task, index, seed),
                                "wall_time_s": wall,
                            }
                        )
                    a.close()
                stages.put(key, records[first:])
                print(
                    f"[data_efficiency] seed {seed} n={n} every={every}: "
                    + ", ".join(
                        f"{r['method']}/{r['task']} {r['success']:.2f}"
                        for r in records
                        if r["seed"] == seed and r["n_demos"] == n and r["subsample"] == every
                    )
                )
    summary = _summarize(records)
    table = _markdown(
        summary,
        source=str(source["name"]),
        target=str(target["name"]),
        episodes=_episodes_text(records),
        seeds=seeds,
        threshold=threshold,
    )
    atomic_write(out / "results.md", lambda f: f.write(table.encode("utf-8")))
    _plot(summary, out / "data_efficiency.png", labels=(str(source["name"]), str(target["name"])))
    wall = time.perf_counter() - t_start
    write_result(
        out / "result.json",
        experiment=str(cfg.experiment_name),
        config=_plain(cfg),
        seeds=seeds,
        metrics={"records": records, "summary": summary, "adversarial_where_bc_below": threshold},
        wall_time_s=wall,
        env_steps=0,
    )
    print(table)
    return {"records": records, "summary": summary, "wall_time_s": wall}


def _episodes_text(records: list[dict[str, Any]]) -> str:
    """How many evaluation episodes each seed's numbers come from, as the records say."""
    by_count: dict[Any, set[int]] = {}
    for r in records:
        by_count.setdefault(r.get("eval_episodes"), set()).add(int(r["seed"]))
    if len(by_count) == 1:
        (count,) = by_count
        if count is not None:
            return f"{count} deterministic evaluation episodes per seed"
    parts = [
        f"{'an unrecorded number' if c is None else c} (seeds {sorted(s)})"
        for c, s in sorted(by_count.items(), key=lambda kv: min(kv[1]))
    ]
    return "deterministic evaluation episodes per seed: " + ", ".join(parts)


def _summarize(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Mean ± std over seeds per (method, task, n, subsample)."""
    groups: dict[tuple[Any, ...], list[float]] = {}
    for r in records:
        groups.setdefault((r["method"], r["task"], r["n_demos"], r["subsample"]), []).append(
            100 * r["success"]
        )
    return [
        {
            "method": m,
            "task": t,
            "n_demos": n,
            "subsample": k,
            "success_pct": float(np.mean(v)),
            "std_pct": float(np.std(v)),
            "n_seeds": len(v),
        }
        for (m, t, n, k), v in sorted(groups.items(), key=lambda kv: (kv[0][3], kv[0][2]))
    ]


def _markdown(
    summary: list[dict[str, Any]],
    *,
    source: str,
    target: str,
    episodes: str,
    seeds: list[int],
    threshold: Any,
) -> str:
    lines = [
        "# Data efficiency: success (%) against the number of demonstrations",
        "",
        f"{episodes} on held-out seeds; seeds "
        f"{seeds}; mean ± std over seeds. 'every k': each demonstration keeps every k-th "
        "transition (the GAIL paper's subsampling). A task uses at most demos.n_source / "
        "demos.n_target demonstrations (result.json: demos_used of each record)."
        + (
            f" Adversarial methods ran only where BC was below {100 * float(threshold):.0f} %"
            " on a task of that seed; — elsewhere; (k of n): the seeds where they ran."
            if threshold is not None
            else ""
        ),
        "",
    ]
    methods = [m for m in METHODS if any(s["method"] == m for s in summary)]
    for role, name in (("source", source), ("target", target)):
        lines += [
            f"## {role}: {name}",
            "",
            "| demos | every | " + " | ".join(methods) + " |",
            "|---|---|" + "---|" * len(methods),
        ]
        keys = sorted({(s["subsample"], s["n_demos"]) for s in summary})
        for k, n in keys:
            cells = []
            for m in methods:
                hit = [
                    s
                    for s in summary
                    if s["method"] == m
                    and s["task"] == role
                    and s["n_demos"] == n
                    and s["subsample"] == k
                ]
                if not hit:
                    cells.append("—")
                    continue
                h = hit[0]
                part = "" if h["n_seeds"] == len(seeds) else f" ({h['n_seeds']} of {len(seeds)})"
                cells.append(f"{h['success_pct']:.0f} ± {h['std_pct']:.0f}{part}")
            lines.append(f"| {n} | {k} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def _plot(summary: list[dict[str, Any]], path: Path, *, labels: tuple[str, str]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, role, name in zip(axes, ("source", "target"), labels, strict=True):
        for m in METHODS:
            for k in sorted({s["subsample"] for s in summary}):
                pts = sorted(
                    (s["n_demos"], s["success_pct"])
                    for s in summary
                    if s["method"] == m and s["task"] == role and s["subsample"] == k
                )
                if pts:
                    xs, ys = zip(*pts, strict=True)
                    ax.plot(
                        xs,
                        ys,
                        marker="o",
                        linestyle="-" if k == 1 else "--",
                        label=f"{m}" + ("" if k == 1 else f" (every {k})"),
                    )
        ax.set_xscale("log", base=2)
        ax.set_xlabel("demonstrations")
        ax.set_title(f"{role}: {name}")
        ax.set_ylim(-5, 105)
    axes[0].set_ylabel("success (%)")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def merge(folder: str | Path, *, out: str | Path | None = None) -> str:
    """Merges the records of every data-efficiency result.json under `folder` (e.g. a
    multirun with one seed per job) into one table and figure; returns the Markdown.

    A cell measured by more than one run (the same seed, demonstrations, subsampling, method
    and task — e.g. BC, which every run of a setting trains first) counts once: the first
    file's, in sorted path order; the others are named on stderr."""
    import json

    folder = Path(folder)
    records, meta = [], {}
    seen: dict[tuple[Any, ...], Path] = {}
    for path in sorted(folder.rglob("result.json")):
        data = json.loads(path.read_text())
        metrics = data.get("metrics", {})
        if "records" not in metrics:
            continue
        cfg = data.get("config", {})
        n_eval = cfg.get("eval", {}).get("episodes")  # for records that do not say it
        for r in metrics["records"]:
            key = tuple(r.get(k) for k in ("seed", "n_demos", "subsample", "method", "task"))
            if key in seen:
                print(f"merge: {path} repeats {key} of {seen[key]}: kept once", file=sys.stderr)
                continue
            seen[key] = path
            records.append({"eval_episodes": n_eval, **r})
        meta = {
            "source": cfg.get("source", {}).get("name", "source"),
            "target": cfg.get("target", {}).get("name", "target"),
            "threshold": metrics.get("adversarial_where_bc_below"),
        }
    if not records:
        raise ValueError(f"no data-efficiency result.json under {folder}")
    summary = _summarize(records)
    seeds = sorted({r["seed"] for r in records})
    table = _markdown(
        summary,
        source=meta["source"],
        target=meta["target"],
        episodes=_episodes_text(records),
        seeds=seeds,
        threshold=meta["threshold"],
    )
    dest = Path(out) if out is not None else folder
    dest.mkdir(parents=True, exist_ok=True)
    atomic_write(dest / "results.md", lambda f: f.write(table.encode("utf-8")))
    _plot(summary, dest / "data_efficiency.png", labels=(meta["source"], meta["target"]))
    return table


if __name__ == "__main__":  # python -m dtail.experiments.data_efficiency FOLDER [--out DIR]
    import argparse

    parser = argparse.ArgumentParser(description=merge.__doc__)
    parser.add_argument("folder")
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    print(merge(args.folder, out=args.out))
