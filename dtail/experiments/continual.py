"""Continual adaptation over a sequence of tasks (issue 15 §1, docs/continual.md):

    dtail experiment=continual_metaworld seed=0

Tasks 0, 1, …, N−1 (`continual.tasks`, Meta-World by default: window-open → window-close →
faucet-open → faucet-close → button-press) are learned one after the other from their
demonstrations (`continual.n_first` for the first, `continual.n_later` for each later one,
collected through the same cache as the chapter-5 runs; task k's with seed `seed + k`;
`continual.expert` is one demonstration spec for every task; `continual.experts`, if set,
a list of one per task).
Rows (`continual.methods`):

- ``DTAIL-GAN``: source training on task 0, then `DTAILGAN.adapt` on each later task,
  reviewing earlier tasks by each selector of `continual.schedules` (``retention``:
  `LowestRetention`, the estimated retention per task; ``bernoulli``: review with
  probability λ, uniform over earlier tasks; ``forgetting_curve``: the two-task timer with a
  uniform choice) — one row per selector, "DTAIL-GAN (<selector>)";
- ``DTAIL-GAN + fine-tuning``: the same agent, never reviewing, no distillation;
- ``BC + ER``: one BC network with per-task heads, each task in turn with a replay memory of
  the earlier tasks' demonstrations in every minibatch (`dtail.baselines.bc_er.BCER`);
- ``BC + fine-tuning``: the same network fitted to each task in turn, no replay.

After each task i every row is evaluated on tasks 0..i (and on task i+1 zero-shot with the
policy of task i, for GEM's FWT, where the two tasks' spaces have the same sizes;
`continual.eval_next`), `eval.episodes` deterministic
episodes on held-out seeds: R[i][j]. The initial (untrained) networks are evaluated on every
task for b_j. The learners never see a reward or success; the review selectors read only
the policy's action error on demonstration states. Metrics (`dtail.eval.continual`):
average final success, BWT (GEM), NBT and FWT (LIBERO), FWT (GEM), and the reviews each
selector spent. Writes result.json, results.md and accuracy_matrix.png in the run folder.

Task 0 trains identically in every DTAIL-GAN row (the fine-tuning row differs only in
`distill_weight`, which acts while adapting), so the first row's source checkpoint
(`checkpoints/dtail-gan-task0.pt`) starts the others. Each trained task of each row and
each evaluated cell is a stage of the run folder's `stages.json`; checkpoints
(`checkpoints/`) are written during training, so a killed run continues from its last
finished task (and within it, from its last checkpoint).
"""

from __future__ import annotations

import dataclasses
import re
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from dtail.run_folder import StageRecord, open_run_folder, resume_flag

__all__ = [
    "CONTINUAL_OWNED",
    "METHODS",
    "continual_problems",
    "partial_summary",
    "row_names",
    "run_continual",
]

METHODS = ("DTAIL-GAN", "DTAIL-GAN + fine-tuning", "BC + ER", "BC + fine-tuning")
"""Methods of `continual.methods` ("DTAIL-GAN" gives one row per selector)."""
SCHEDULES = ("retention", "bernoulli", "forgetting_curve", "never")
"""Selectors of `continual.schedules` (`dtail.adaptation.continual.make_selector`);
``never`` is the control of what the reviews add: no review, distillation and heads kept
(``DTAIL-GAN + fine-tuning`` drops the distillation too)."""

#: What the job writes in its run folder (globs): removed by ``resume=false``.
CONTINUAL_OWNED: tuple[str, ...] = (
    "stages.json",
    "result.json",
    "results.md",
    "accuracy_matrix.png",
    "checkpoints",
    "tensorboard",
)


def _plain(node: Any) -> Any:
    return OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else node


def _slug(name: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")


def row_names(methods: list[str], schedules: list[str]) -> list[str]:
    """The result rows of `methods` and `schedules`, in order."""
    rows: list[str] = []
    for m in methods:
        if m == "DTAIL-GAN":
            rows += [f"DTAIL-GAN ({s})" for s in schedules]
        else:
            rows.append(m)
    return rows


def continual_problems(cfg: DictConfig) -> list[str]:
    """Every problem of the `continual` job's settings (for `dtail.validation`)."""
    from dtail.agents import DTAILGANConfig
    from dtail.baselines import BCConfig
    from dtail.envs import task_names

    problems: list[str] = []
    ct = cfg.get("continual")
    if not isinstance(ct, Mapping | DictConfig):
        return [f"continual must be a mapping of the job's settings, got {ct!r}"]
    ct = _plain(ct)
    tasks = ct.get("tasks")
    names = set(task_names())
    if not isinstance(tasks, list) or len(tasks) < 2:
        problems.append(f"continual.tasks must list at least 2 task names, got {tasks!r}")
    else:
        bad = [t for t in tasks if t not in names]
        if bad:
            problems.append(f"continual.tasks has unknown tasks {bad}")
        if len(set(map(str, tasks))) != len(tasks):
            problems.append(f"continual.tasks repeats a task: {tasks}")
    methods = ct.get("methods")
    if not isinstance(methods, list) or not methods:
        problems.append(f"continual.methods must be a non-empty list from {METHODS}")
    elif [m for m in methods if m not in METHODS]:
        problems.append(
            f"continual.methods has unknown methods {[m for m in methods if m not in METHODS]}; "
            f"known: {list(METHODS)}"
        )
    schedules = ct.get("schedules")
    if isinstance(methods, list) and "DTAIL-GAN" in methods:
        if not isinstance(schedules, list) or not schedules:
            problems.append(f"continual.schedules must be a non-empty list from {SCHEDULES}")
        elif [s for s in schedules if s not in SCHEDULES]:
            problems.append(
                f"continual.schedules has unknown selectors "
                f"{[s for s in schedules if s not in SCHEDULES]}; known: {list(SCHEDULES)}"
            )
        else:
            from dtail.adaptation.continual import make_selector

            params = ct.get("schedule_params") or {}
            for s in schedules:
                try:
                    make_selector(s, seed=0, **dict(params.get(s) or {}))
                except (TypeError, ValueError) as e:
                    problems.append(f"continual.schedule_params.{s}: {e}")
    for key in ("n_first", "n_later", "first_timesteps", "task_timesteps"):
        v = ct.get(key)
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            problems.append(f"continual.{key} must be a positive int, got {v!r}")
    mem = ct.get("er_memory_demos")
    if mem is not None and (isinstance(mem, bool) or not isinstance(mem, int) or mem < 1):
        problems.append(f"continual.er_memory_demos must be null or an int >= 1, got {mem!r}")
    if not isinstance(ct.get("eval_next", True), bool):
        problems.append(f"continual.eval_next must be true or false, got {ct.get('eval_next')!r}")
    expert = ct.get("experts") or ct.get("expert")
    key = "continual.experts" if ct.get("experts") else "continual.expert"
    specs = expert if isinstance(expert, list) else [expert]
    if isinstance(expert, list) and isinstance(tasks, list) and len(expert) != len(tasks):
        problems.append(f"{key} lists {len(expert)} demonstration specs for {len(tasks)} tasks")
    if not all(isinstance(e, Mapping) and "kind" in e for e in specs):
        problems.append(
            f"{key} must be a demonstration spec with kind (continual.experts: a list of one "
            f"per task), got {expert!r}"
        )
    episodes = OmegaConf.select(cfg, "eval.episodes", default=None)
    if isinstance(episodes, bool) or not isinstance(episodes, int) or not 1 <= episodes <= 10_000:
        problems.append(f"eval.episodes must be an int in [1, 10000], got {episodes!r}")
    seed = cfg.get("seed")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 10_000:
        problems.append(f"seed must be an int in [0, 9999], got {seed!r}")
    for node, cls in (("agent", DTAILGANConfig), ("bc.config", BCConfig)):
        value = OmegaConf.select(cfg, node, default=None)
        try:
            cls.from_dict(_plain(value) or {})
        except (TypeError, ValueError) as e:
            problems.append(f"{node}: {e}")
    epochs = OmegaConf.select(cfg, "bc.epochs", default=None)
    if isinstance(epochs, bool) or not isinstance(epochs, int) or epochs < 1:
        problems.append(f"bc.epochs must be a positive int, got {epochs!r}")
    return problems


def run_continual(cfg: DictConfig) -> dict[str, Any]:
    """The `continual` job (see the module docstring). Returns the result dict it writes.

    Raises:
        SystemExit: bad settings; the run folder in use by another run or holding a run of
            other settings (``resume=false`` starts over).
    """
    problems = continual_problems(cfg)
    if problems:
        raise SystemExit("dtail: continual: " + "; ".join(problems))
    t_start = time.perf_counter()
    out = Path(str(cfg.output_dir))
    with open_run_folder(
        out,
        job="continual",
        cfg=cfg,
        owned=CONTINUAL_OWNED,
        resume=resume_flag(cfg),
        ignore=("continual.methods", "continual.schedules"),  # rows keep their own stages
    ) as stages:
        if cfg.get("torch_threads"):
            torch.set_num_threads(int(cfg.torch_threads))
        return _Run(cfg, out, stages).run(t_start)


class _Run:
    """One continual run: tasks, demonstrations, evaluation, stages."""

    def __init__(self, cfg: DictConfig, out: Path, stages: StageRecord) -> None:
        from dtail.pipeline import _cache_dir, get_demonstrations

        self.cfg, self.out, self.stages = cfg, out, stages
        ct = _plain(cfg.continual)
        self.ct = ct
        self.seed = int(cfg.seed)
        self.tasks = [str(t) for t in ct["tasks"]]
        self.n_eval = int(cfg.eval.episodes)
        self.eval_next = bool(ct.get("eval_next", True))
        self.ckpt = out / "checkpoints"
        self.ckpt.mkdir(parents=True, exist_ok=True)
        cache = _cache_dir(cfg)
        self.demos = []
        experts = ct.get("experts") or ct["expert"]
        for k, name in enumerate(self.tasks):
            n = int(ct["n_first"] if k == 0 else ct["n_later"])
            d, _ = get_demonstrations(
                {"name": name, "physics": None},
                dict(experts[k] if isinstance(experts, list) else experts),
                n=n,
                seed=self.seed + k,
                cache_dir=cache,
                out_dir=out,
            )
            self.demos.append(d)

    # -- evaluation -------------------------------------------------------------------------

    def _success(self, policy: Any, j: int, index: int) -> float:
        from dtail.eval import evaluate

        return evaluate(
            policy, self.tasks[j], n_episodes=self.n_eval, seed=self.seed, task=index
        ).success_rate

    def _row(self, key: str, policy: Any, i: int) -> list[float | None]:
        """R[i][·]: tasks 0..i with their own index, task i+1 zero-shot with task i's."""
        n = len(self.tasks)
        row: list[float | None] = [None] * n
        last = min(n - 1, i + 1) if self.eval_next else i
        if last > i and not self._same_spaces(i, last):
            last = i  # zero-shot needs task i's observation and action sizes
        for j in range(last + 1):
            cell = f"{key}/eval{j}"
            if not self.stages.done(cell):
                self.stages.put(cell, self._success(policy, j, min(j, i)))
            row[j] = float(self.stages.get(cell))
        return row

    def _same_spaces(self, i: int, j: int) -> bool:
        a, b = self.demos[i], self.demos[j]
        return (a.obs_dim, a.act_dim) == (b.obs_dim, b.act_dim)

    def _initial(self, family: str, build: Any) -> list[float]:
        """b_j: the untrained network of a family ("dtail" / "bc") on every task."""
        key = f"init/{family}"
        if not self.stages.done(key):
            policy = build()
            b = [self._success(policy, j, j) for j in range(len(self.tasks))]
            if hasattr(policy, "close"):
                policy.close()
            self.stages.put(key, b)
        return [float(v) for v in self.stages.get(key)]

    # -- rows -------------------------------------------------------------------------------

    def _agent_config(self, finetune: bool) -> Any:
        from dtail.agents import DTAILGANConfig

        c = DTAILGANConfig.from_dict(_plain(self.cfg.agent) or {})
        return dataclasses.replace(c, distill_weight=0.0) if finetune else c

    def _selector(self, name: str) -> Any:
        from dtail.adaptation.continual import make_selector

        params = dict((self.ct.get("schedule_params") or {}).get(name) or {})
        return make_selector(name, seed=self.seed, **params)

    def _dtail_row(self, row: str, schedule: str, *, finetune: bool = False) -> dict[str, Any]:
        from dtail.agents import DTAILGAN
        from dtail.agents.dtail_gan import adapt_phase

        cfg = self._agent_config(finetune=finetune)
        base = self._agent_config(finetune=False)
        path = self.ckpt / f"{_slug(row)}.pt"
        # task 0 trains the same way in every DTAIL-GAN row (distillation only acts while
        # adapting): the first row's source checkpoint starts the others
        shared = self.ckpt / "dtail-gan-task0.pt"
        tb = str(self.out / "tensorboard" / _slug(row))
        every = int(self.cfg.get("checkpoint_every", 10))
        agent = None
        stages: list[dict[str, Any]] = []
        for i, name in enumerate(self.tasks):
            key = f"{_slug(row)}/task{i}"
            if self.stages.done(key):
                stages.append(self.stages.get(key))
                continue
            if agent is None:
                if path.exists():
                    agent = DTAILGAN.load(path, config=cfg, tensorboard_log=tb, verbose=0)
                elif i == 0 and shared.exists():  # another row's task 0: the same training
                    agent = DTAILGAN.load(shared, config=base, tensorboard_log=tb, verbose=0)
                    agent.config = cfg  # distill_weight differs at most: read when adapting
                else:
                    agent = DTAILGAN(name, self.demos[0], config=cfg, seed=self.seed, verbose=0)
            t0 = time.perf_counter()
            if i == 0:
                agent.train(
                    int(self.ct["first_timesteps"]), checkpoint_path=path, checkpoint_every=every
                )
                if not shared.exists():
                    src = DTAILGAN.load(path, verbose=0)
                    src.config = base
                    src.save(shared)
                    src.close()
            else:
                agent.adapt(
                    name,
                    self.demos[i],
                    schedule=self._selector(schedule),
                    total_timesteps=int(self.ct["task_timesteps"]),
                    checkpoint_path=path,
                    checkpoint_every=every,
                )
            phase_name = "source" if i == 0 else adapt_phase(i)
            phase = agent.counters.phases[phase_name]
            curve = [
                float(h["success"])
                for h in agent.history
                if h["phase"] == phase_name and h["task"] == name
            ]
            reviews = list(phase.task_iterations[:i]) if i else []
            row_i = self._row(key, agent, i)
            stage: dict[str, Any] = {
                "row": row_i,
                "reviews": reviews,
                "review_env_steps": round(
                    sum(reviews) * phase.env_steps / max(1, phase.iterations)
                ),
                "iterations": int(phase.iterations),
                "env_steps": int(phase.env_steps),
                "wall_time_s": float(phase.wall_time_s),
                "eval_wall_time_s": time.perf_counter() - t0 - float(phase.wall_time_s),
                "curve": curve,
                "schedule_state": _jsonable(agent.schedule_state) if i else None,
            }
            self.stages.put(key, stage)
            print(f"[continual] {row} after {name}: R = {_fmt(row_i)} reviews={reviews}")
            stages.append(stage)
        if agent is not None:
            agent.close()
        return {"stages": stages, "schedule": schedule, "agent": cfg.to_dict()}

    def _bc_row(self, row: str) -> dict[str, Any]:
        from dtail.baselines import BC, BCER

        replay = row == "BC + ER"
        bc_cfg = dict(_plain(self.cfg.bc.get("config")) or {})
        epochs = int(self.cfg.bc.epochs)
        memory = self.ct.get("er_memory_demos")
        model: Any = None
        stages: list[dict[str, Any]] = []
        for i, name in enumerate(self.tasks):
            key = f"{_slug(row)}/task{i}"
            path = self.ckpt / f"{_slug(row)}-task{i}.pt"
            if self.stages.done(key) and path.exists():
                stages.append(self.stages.get(key))
                model = None
                continue
            if model is None:
                prev = self.ckpt / f"{_slug(row)}-task{i - 1}.pt"
                cls = BCER if replay else BC
                if i > 0:
                    model = cls.load(prev)
                    if replay:
                        model.memory_demos = memory
                elif replay:
                    model = BCER(name, self.demos[0], config=bc_cfg, seed=self.seed,
                                 memory_demos=memory)  # fmt: skip
                else:
                    model = BC(name, self.demos[0], config=bc_cfg, seed=self.seed)
            t0 = time.perf_counter()
            if i == 0:
                model.train(epochs, tasks=[0])
            elif replay:
                model.learn(name, self.demos[i], epochs=epochs)
            else:
                model.finetune(name, self.demos[i], epochs=epochs)
            wall = time.perf_counter() - t0
            model.save(path)
            row_i = self._row(key, model, i)
            stage = {
                "row": row_i,
                "epochs": epochs,
                "wall_time_s": wall,
                "replayed_pairs": int(getattr(model, "replayed", 0)),
            }
            self.stages.put(key, stage)
            print(f"[continual] {row} after {name}: R = {_fmt(row_i)}")
            stages.append(stage)
        return {"stages": stages, "epochs": epochs, "memory_demos": memory if replay else None}

    # -- the run ----------------------------------------------------------------------------

    def run(self, t_start: float) -> dict[str, Any]:
        from dtail.agents import DTAILGAN
        from dtail.baselines import BC
        from dtail.eval import write_result
        from dtail.eval.continual import continual_metrics, plot_accuracy_matrices

        methods = list(self.ct["methods"])
        schedules = list(self.ct.get("schedules") or [])
        rows = row_names(methods, schedules)
        results: dict[str, Any] = {}
        init: dict[str, list[float]] = {}
        n = len(self.tasks)

        def fresh_dtail() -> Any:
            a = DTAILGAN(
                self.tasks[0], self.demos[0], config=self._agent_config(False), seed=self.seed,
                verbose=0,
            )  # fmt: skip
            for k in range(1, n):
                a._add_task(self.tasks[k], self.demos[k])
            return a

        def fresh_bc() -> Any:
            cfg = {**(_plain(self.cfg.bc.get("config")) or {}), "task_heads": True}
            m = BC(self.tasks[0], self.demos[0], config=cfg, seed=self.seed)
            for k in range(1, n):
                m.add_task(self.tasks[k], self.demos[k])
            return m

        for row in rows:
            family = "dtail" if row.startswith("DTAIL-GAN") else "bc"
            if family not in init:
                init[family] = self._initial(family, fresh_dtail if family == "dtail" else fresh_bc)
            if row == "DTAIL-GAN + fine-tuning":
                entry = self._dtail_row(row, "never", finetune=True)
            elif family == "dtail":
                entry = self._dtail_row(row, row[len("DTAIL-GAN (") : -1])
            else:
                entry = self._bc_row(row)
            r = np.array(
                [[np.nan if v is None else v for v in s["row"]] for s in entry["stages"]],
                np.float64,
            )
            curves = [s.get("curve") or [] for s in entry["stages"]]
            metrics = continual_metrics(r, init[family], curves)
            if family == "dtail":
                reviews = [s["reviews"] for s in entry["stages"]]
                metrics["reviews_per_task"] = reviews
                metrics["reviews_total"] = int(sum(sum(x) for x in reviews))
                metrics["review_env_steps"] = int(
                    sum(s["review_env_steps"] for s in entry["stages"])
                )
                metrics["env_steps"] = int(sum(s["env_steps"] for s in entry["stages"]))
            metrics["wall_time_s"] = float(sum(s["wall_time_s"] for s in entry["stages"]))
            results[row] = {**metrics, **{k: v for k, v in entry.items() if k != "stages"},
                            "stages": entry["stages"]}  # fmt: skip
        comparison = _review_comparison(results)
        matrices = {row: np.array(results[row]["accuracy_matrix"], dtype=float) for row in rows}
        matrices = {k: np.where(np.isnan(v), np.nan, v) for k, v in matrices.items()}
        plot_accuracy_matrices(
            matrices,
            self.tasks,
            self.out / "accuracy_matrix.png",
            title=f"R[i][j], seed {self.seed}, {self.n_eval} episodes per cell",
        )
        table = _markdown(results, rows, self.tasks, self.seed, self.n_eval, comparison)
        from dtail._io import atomic_write

        atomic_write(self.out / "results.md", lambda f: f.write(table.encode("utf-8")))
        wall = time.perf_counter() - t_start
        write_result(
            self.out / "result.json",
            experiment=str(self.cfg.experiment_name),
            config=_plain(self.cfg),
            seeds=self.seed,
            metrics={
                "tasks": self.tasks,
                "rows": results,
                "initial_success": init,
                "review_comparison": comparison,
                "eval_episodes": self.n_eval,
            },
            wall_time_s=wall,
            env_steps=int(sum(r.get("env_steps", 0) for r in results.values())),
        )
        print(table)
        return {"rows": results, "review_comparison": comparison, "wall_time_s": wall}


def _fmt(row: list[float | None]) -> str:
    return "[" + ", ".join("—" if v is None else f"{100 * v:.0f}" for v in row) + "]"


def _jsonable(x: Any) -> Any:
    if isinstance(x, Mapping):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.generic):
        return x.item()
    return x


def _review_comparison(results: Mapping[str, Any]) -> dict[str, Any] | None:
    """Reviews of the retention selector over Bernoulli's, with both rows' BWT."""
    a, b = results.get("DTAIL-GAN (retention)"), results.get("DTAIL-GAN (bernoulli)")
    if a is None or b is None:
        return None
    ra, rb = a["reviews_total"], b["reviews_total"]
    return {
        "retention_reviews": ra,
        "bernoulli_reviews": rb,
        "ratio": None if rb == 0 else ra / rb,
        "retention_bwt": a["bwt"],
        "bernoulli_bwt": b["bwt"],
        "retention_final": a["average_final_success"],
        "bernoulli_final": b["average_final_success"],
    }


def _pct(v: Any, signed: bool = False) -> str:
    if v is None:
        return "—"
    return f"{100 * v:+.1f}" if signed else f"{100 * v:.1f}"


def _markdown(
    results: Mapping[str, Any],
    rows: list[str],
    tasks: list[str],
    seed: int,
    n_eval: int,
    comparison: Mapping[str, Any] | None,
) -> str:
    lines = [
        "# Continual adaptation: " + " → ".join(tasks),
        "",
        f"Seed {seed}; {n_eval} deterministic evaluation episodes per cell on held-out seeds. "
        "Average final success = mean of R's last row; BWT (GEM) = mean_j<N−1 R[N−1][j] − "
        "R[j][j] (pp); NBT (LIBERO, ≥ 0 = forgetting); FWT (GEM) = mean_j≥1 R[j−1][j] − b_j "
        "(zero-shot on the next task); FWT (LIBERO) = mean success on each task over its "
        "own learning phase's curve points (or R[k][k]). Reviews: iterations spent on earlier "
        "tasks.",
        "",
        "| method | avg final (%) | BWT (pp) | NBT (pp) | FWT GEM (pp) | FWT LIBERO (%) "
        "| reviews | train wall (s) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        r = results[row]
        lines.append(
            f"| {row} | {_pct(r['average_final_success'])} | {_pct(r['bwt'], True)} "
            f"| {_pct(r['nbt_libero'], True)} | {_pct(r.get('fwt_gem'), True)} "
            f"| {_pct(r['fwt_libero'])} | {r.get('reviews_total', '—')} "
            f"| {r['wall_time_s']:.0f} |"
        )
    lines += ["", "Accuracy matrices R[i][j] (%; rows: after task i):", ""]
    for row in rows:
        lines += [f"**{row}**", "", "| after \\ on | " + " | ".join(tasks) + " |"]
        lines.append("|---" * (len(tasks) + 1) + "|")
        for t, vals in zip(tasks, results[row]["accuracy_matrix"], strict=False):
            lines.append(f"| {t} | " + " | ".join(_pct(v) for v in vals) + " |")
        lines.append("")
    if comparison is not None:
        ratio = comparison["ratio"]
        lines.append(
            f"Reviews: retention {comparison['retention_reviews']} vs Bernoulli "
            f"{comparison['bernoulli_reviews']}"
            + (f" ({100 * ratio:.0f} %)" if ratio is not None else "")
            + f"; BWT {_pct(comparison['retention_bwt'], True)} vs "
            f"{_pct(comparison['bernoulli_bwt'], True)} pp."
        )
    return "\n".join(lines) + "\n"


def partial_summary(folder: str | Path) -> str:
    """The metrics of every row whose tasks have all finished in a run folder's
    `stages.json` (e.g. while the run goes on), as Markdown lines."""
    import json

    from dtail.eval.continual import continual_metrics

    stages = json.loads((Path(folder) / "stages.json").read_text())
    n = None
    lines = []
    slugs = sorted({k.split("/")[0] for k in stages if "/task" in k})
    for slug in slugs:
        done = []
        while f"{slug}/task{len(done)}" in stages:
            done.append(stages[f"{slug}/task{len(done)}"])
        n = n or len(done[0]["row"])
        family = "dtail" if slug.startswith("dtail") else "bc"
        if len(done) < n:
            lines.append(f"- {slug}: {len(done)} of {n} tasks finished")
            continue
        r = np.array([[np.nan if v is None else v for v in s["row"]] for s in done])
        m = continual_metrics(r, stages.get(f"init/{family}"), [s.get("curve") or [] for s in done])
        reviews = [s.get("reviews", []) for s in done]
        lines.append(
            f"- {slug}: final {_pct(m['average_final_success'])} %, BWT "
            f"{_pct(m['bwt'], True)} pp, NBT {_pct(m['nbt_libero'], True)} pp, FWT (GEM) "
            f"{_pct(m.get('fwt_gem'), True)} pp, FWT (LIBERO) {_pct(m['fwt_libero'])} %, "
            f"reviews {reviews} = {sum(map(sum, reviews))}, last row {_fmt(done[-1]['row'])}, "
            f"train wall {sum(s['wall_time_s'] for s in done):.0f} s"
        )
    return "\n".join(lines)


if __name__ == "__main__":  # python -m dtail.experiments.continual RUN_FOLDER
    import sys

    print(partial_summary(sys.argv[1]))
