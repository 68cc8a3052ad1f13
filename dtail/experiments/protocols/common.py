"""What every protocol run shares: its config, run folder, stage record, checkpoints, the
evaluation protocol (DESIGN §3) and the result files.

A `ProtocolRun` is handed to each method's runner (`dtail.experiments.protocols.registry`).
Each finished method's entry is kept in the folder's `stages.json` (``entry/<method>``), each
finished evaluation too (``<key>/<role>``), so a rerun of the same command in the same folder
returns at once for finished rows and continues an unfinished one from its checkpoint.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from dtail.eval.tables import entry_label
from dtail.run_folder import StageRecord, extend_flag

__all__ = [
    "ProtocolRun",
    "budget_dependent_settings",
    "entry_label",
    "plain",
    "same_spaces",
    "task_spaces",
    "warn_budget_dependent",
]


def plain(node: Any) -> Any:
    """A config node as plain Python (interpolations resolved)."""
    return OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else node


def budget_dependent_settings(cfg: DictConfig, protocol: str) -> list[str]:
    """The settings of the rows asked for (``cfg.methods``) that can be continued to a larger
    budget (`Method.extends`) but whose schedule depends on the budget — a step-size or
    demonstration-term schedule other than constant, a reward frozen part-way — each as
    ``"node.key: value"``. A row with any of them, continued by ``extend=true``, is not the
    row a run with the larger budget makes from the start."""
    from dtail.experiments.protocols.registry import methods

    known = methods(protocol)
    found: list[str] = []
    for name in cfg.get("methods") or []:
        method = known.get(str(name))
        if method is None or not method.extends:
            continue
        for node in method.reads:
            settings = plain(cfg.get(node)) or {}
            for key in ("lr_schedule", "trpo_bc_schedule"):
                value = settings.get(key, "constant")
                weighted = key != "trpo_bc_schedule" or settings.get("trpo_bc_weight")
                if value != "constant" and weighted:
                    found.append(f"{node}.{key}: {value}")
            if float(settings.get("reward_freeze_at", 1.0)) < 1.0:
                found.append(f"{node}.reward_freeze_at: {settings['reward_freeze_at']}")
    return list(dict.fromkeys(found))


def warn_budget_dependent(cfg: DictConfig, protocol: str) -> None:
    """With ``extend=true``, names on stderr each `budget_dependent_settings` of the run."""
    if extend_flag(cfg):
        for setting in budget_dependent_settings(cfg, protocol):
            print(
                f"dtail: extend=true with {setting}: a row continued to a larger budget is "
                "not the row that budget makes from the start",
                file=sys.stderr,
            )


def task_spaces(task: Mapping[str, Any]) -> tuple[Any, Any]:
    """(observation space, action space) of a task ``{"name", "physics"}`` (physics changes
    neither)."""
    from dtail.envs import get_task

    info = get_task(str(task["name"])).info()
    return info.observation_space, info.action_space


def _describe_space(space: Any) -> str:
    n = getattr(space, "n", None)
    return f"Discrete({int(n)})" if n is not None else f"Box{tuple(space.shape)}"


def same_spaces(a: Mapping[str, Any], b: Mapping[str, Any]) -> str | None:
    """None when tasks `a` and `b` have the same observation and action spaces (shape and
    kind), else the two tasks' spaces in words."""
    (obs_a, act_a), (obs_b, act_b) = task_spaces(a), task_spaces(b)
    same = (
        obs_a.shape == obs_b.shape
        and type(act_a) is type(act_b)
        and getattr(act_a, "n", None) == getattr(act_b, "n", None)
        and act_a.shape == act_b.shape
    )
    if same:
        return None
    return (
        f"{a['name']}: obs {_describe_space(obs_a)}, act {_describe_space(act_a)}; "
        f"{b['name']}: obs {_describe_space(obs_b)}, act {_describe_space(act_b)}"
    )


class ProtocolRun:
    """One protocol run in its locked run folder: config, stages, checkpoints, evaluation.

    Args:
        cfg: the composed config.
        out: the run folder.
        stages: its stage record.
    """

    def __init__(self, cfg: DictConfig, out: Path, stages: StageRecord) -> None:
        self.cfg, self.out, self.stages = cfg, out, stages
        self.seed = int(cfg.seed)
        self.n_eval = int(cfg.eval.episodes)
        self.ckpt_dir = out / "checkpoints"
        self.tb = str(out / "tensorboard")
        self.checkpoint_every = int(cfg.checkpoint_every)
        self.t_start = time.perf_counter()
        variant = cfg.get("variant")
        self.variant: str | None = str(variant) if variant else None
        """A sweep point's label (config key `variant`, e.g. ``"lam=0.1"``) or None."""

    @property
    def result_name(self) -> str:
        """The experiment name result.json records: ``experiment_name`` and, for a sweep
        point, ``" [<variant>]"`` (so that `dtail.eval.aggregate` keeps the points apart)."""
        name = str(self.cfg.experiment_name)
        return f"{name} [{self.variant}]" if self.variant else name

    def settings(self, node: str) -> dict[str, Any]:
        """A config node as a plain dict ({} when absent or null)."""
        return dict(plain(self.cfg.get(node)) or {})

    def budget(self, key: str) -> int | None:
        """``budget.<key>`` as an int, or None when null."""
        value = self.cfg.budget.get(key)
        return None if value is None else int(value)

    def checkpoint(self, name: str) -> Path:
        """``checkpoints/<name>`` (the folder is created)."""
        self.ckpt_dir.mkdir(parents=True, exist_ok=True)
        return self.ckpt_dir / name

    def evaluate(self, policy: Any, task: Mapping[str, Any], index: int | None = None) -> Any:
        """`dtail.eval.evaluate`: ``eval.episodes`` deterministic episodes of `task` on the
        held-out seeds of this run's seed (`index`: the agent's task, or None)."""
        from dtail.eval import evaluate

        return evaluate(
            policy,
            str(task["name"]),
            n_episodes=self.n_eval,
            seed=self.seed,
            physics=task.get("physics") or None,
            task=index,
        )

    def stage_eval(self, key: str, fn: Callable[[], Any]) -> Any:
        """The `EvalResult` of stage `key`: recorded by an earlier run, or `fn()` recorded."""
        from dtail.eval import EvalResult

        if self.stages.done(key):
            return EvalResult.from_dict(self.stages.get(key))
        res = fn()
        self.stages.put(key, res.to_dict())
        print(f"[{key}] {res}")
        return res

    def stage_entry(self, method: str, fn: Callable[[], dict[str, Any]]) -> dict[str, Any]:
        """The result.json entry of `method`: recorded by an earlier run, or `fn()` recorded."""
        key = f"entry/{method}"
        if self.stages.done(key):
            return dict(self.stages.get(key))
        entry = fn()
        self.stages.put(key, entry)
        return entry

    def finish(
        self,
        name: str,
        results: dict[str, Any],
        meta: dict[str, Any],
        *,
        env_steps: int,
        protocol: str,
        table: Callable[[list[dict[str, Any]]], str],
        header: str,
    ) -> dict[str, Any]:
        """Writes result.json and results.md (`header`, then the run's column of `table`)
        and returns the job's result dict."""
        from dtail._io import atomic_write
        from dtail.eval import write_result
        from dtail.experiments.protocols import episodes_text, protocol_row

        cfg = self.cfg
        wall = time.perf_counter() - self.t_start
        write_result(
            self.out / "result.json",
            experiment=self.result_name,
            config=plain(cfg),
            seeds=self.seed,
            metrics={"methods": results, **meta},
            wall_time_s=wall,
            env_steps=env_steps,
        )
        column = str(cfg.get("table_experiment") or name)
        text_table = table([protocol_row(protocol, column, m, e) for m, e in results.items()])
        text = (
            f"# {self.result_name} (seed {self.seed}): {header}; wall time {wall:.0f} s on "
            f"this machine; {episodes_text(results, self.n_eval)}.\n\n{text_table}\n"
        )
        atomic_write(self.out / "results.md", lambda f: f.write(text.encode("utf-8")))
        print(text_table)
        print(f"results in {self.out}")
        return {
            "experiment": name,
            "seed": self.seed,
            "methods": results,
            **meta,
            "wall_time_s": wall,
        }
