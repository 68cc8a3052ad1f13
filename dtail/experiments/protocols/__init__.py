"""The experiment protocols of thesis chapters 3 and 4 and their method registry.

- ``domain_adaptation`` (chapter 3, Table 3.3; `dtail.experiments.protocols.domain`):
  expert-domain demonstrations → the learner domain; the learner-domain return (and success)
  of DAIL-GAN (ours and the thesis's settings), GAIL / BC where the spaces allow, and TRPO on
  the learner domain's true reward (the upper bound);
- ``task_adaptation`` (chapter 4, Table 4.3; `dtail.experiments.protocols.task`): a source
  task with 30 demonstrations and a target task with 15; the target success and return of
  TAIL-GAN (ours and the literal Algorithm 3), PPO + fine-tuning and BC.

Each method is a `Method` of the registry (`methods(protocol)`, `register_method`): a name →
the function that fits, adapts and evaluates it in the run folder and returns its
result.json entry. Each protocol job runs inside `dtail.run_folder.open_run_folder` (lock,
config fingerprint, resume) and writes result.json (`dtail.eval.write_result`) and
results.md with its thesis table (`dtail.eval.tables.table_3_3` / `table_4_3`);
`python -m dtail.eval.aggregate FOLDER` merges the seeds of a multirun.

`protocol_problems(cfg)` lists, before any work, what makes a configuration impossible to
run: the same task and physics in both domains of a domain-adaptation run, a method the
protocol cannot run (BC across different action spaces, an agent not installed), λ < 0.
`dtail.validation` reports them with every other problem of the config.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from typing import Any

from omegaconf import DictConfig, OmegaConf

from dtail.experiments.protocols.registry import (
    DOMAIN_ADAPTATION,
    PROTOCOLS,
    TASK_ADAPTATION,
    Method,
    MethodNotAvailable,
    get_method,
    method_problems,
    methods,
    register_method,
)

__all__ = [
    "AGENT_NODES",
    "DOMAIN_ADAPTATION",
    "PROTOCOLS",
    "PROTOCOL_TASKS",
    "TASK_ADAPTATION",
    "Method",
    "MethodNotAvailable",
    "episodes_text",
    "get_method",
    "method_problems",
    "methods",
    "protocol_problems",
    "protocol_row",
    "register_method",
    "run_domain_adaptation",
    "run_task_adaptation",
]

#: Protocol → (role, config key) of its two tasks.
PROTOCOL_TASKS: dict[str, tuple[tuple[str, str], tuple[str, str]]] = {
    DOMAIN_ADAPTATION: (("expert", "expert_domain"), ("learner", "learner_domain")),
    TASK_ADAPTATION: (("source", "source"), ("target", "target")),
}
#: Protocol → the adversarial agents' config nodes (each may set λ, `lam`).
AGENT_NODES: dict[str, tuple[str, ...]] = {
    DOMAIN_ADAPTATION: ("dail_agent", "dail_thesis_agent"),
    TASK_ADAPTATION: ("tail_agent", "tail_literal_agent"),
}


def run_domain_adaptation(cfg: DictConfig) -> dict[str, Any]:
    """The `domain_adaptation` job (`dtail.experiments.protocols.domain`)."""
    from dtail.experiments.protocols.domain import run_domain_adaptation as run

    return run(cfg)


def run_task_adaptation(cfg: DictConfig) -> dict[str, Any]:
    """The `task_adaptation` job (`dtail.experiments.protocols.task`)."""
    from dtail.experiments.protocols.task import run_task_adaptation as run

    return run(cfg)


def _task(cfg: DictConfig, key: str) -> dict[str, Any] | None:
    """``cfg[key]`` as ``{"name", "physics"}`` when it names a known task, else None (the
    config checks report it)."""
    from dtail.envs import task_names

    try:
        node = OmegaConf.select(cfg, key, default=None)
        value = OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else None
    except Exception:
        return None
    if not isinstance(value, Mapping) or value.get("name") not in task_names():
        return None
    return {"name": str(value["name"]), "physics": value.get("physics") or None}


def _is_mujoco(task: Mapping[str, Any]) -> bool:
    from dtail.envs import get_task

    return bool(get_task(str(task["name"])).mujoco)


def _effective(task: Mapping[str, Any]) -> tuple[str, Any]:
    """(base task, merged physics) of a task: a variant such as ``door-friction4`` is
    ``door`` with its overrides."""
    from dtail.envs import get_task
    from dtail.envs.physics import merge_physics

    entry = get_task(str(task["name"]))
    physics: Any
    try:
        physics = merge_physics(entry.physics, task.get("physics"))
    except ValueError:
        physics = task.get("physics")  # reported by the config checks
    return (entry.variant_of or entry.name, physics or {})


def protocol_problems(cfg: DictConfig) -> list[str]:
    """What makes `cfg` (a `domain_adaptation` or `task_adaptation` job) impossible to run,
    each problem naming the key and the value: the two tasks the same task and physics, a
    method that is unknown, not installed or that the protocol cannot run on these tasks,
    an agent's λ (`lam`) below 0, physics overrides on a task that is not MuJoCo. Empty
    when there is none (or the job is another one)."""
    protocol = str(cfg.get("job"))
    if protocol not in PROTOCOLS:
        return []
    problems: list[str] = []
    (role_a, key_a), (role_b, key_b) = PROTOCOL_TASKS[protocol]
    task_a, task_b = _task(cfg, key_a), _task(cfg, key_b)
    for key, task in ((key_a, task_a), (key_b, task_b)):
        if task is not None and task["physics"] and not _is_mujoco(task):
            problems.append(
                f"{key}.physics={task['physics']!r}: physics overrides apply to MuJoCo tasks "
                f"only (door, hammer, Meta-World), not {task['name']!r}"
            )
    if task_a is not None and task_b is not None and _effective(task_a) == _effective(task_b):
        base, physics = _effective(task_a)
        what = (
            "domain adaptation learns in another domain than the demonstrations'; change "
            f"{key_b}.name or {key_b}.physics"
            if protocol == DOMAIN_ADAPTATION
            else f"task adaptation needs two tasks; change {key_b}.name"
        )
        problems.append(
            f"{key_a} and {key_b} are the same task and physics ({base}, physics "
            f"{physics or 'default'}): {what}"
        )
    names = OmegaConf.select(cfg, "methods", default=None)
    if names is not None and OmegaConf.is_list(names):
        tasks = {role_a: task_a, role_b: task_b}
        if task_a is None or task_b is None:  # the tasks' own problems come first
            known = methods(protocol)
            problems += [
                f"methods: {n!r} is not a {protocol} method; known: {list(known)}"
                for n in names
                if n not in known
            ]
        else:
            problems += method_problems(protocol, list(names), tasks)  # type: ignore[arg-type]
    for node in AGENT_NODES[protocol]:
        lam = OmegaConf.select(cfg, f"{node}.lam", default=None)
        if lam is None:
            continue
        if (
            isinstance(lam, bool)
            or not isinstance(lam, numbers.Real)
            or not math.isfinite(float(lam))
            or lam < 0
        ):
            problems.append(
                f"{node}.lam must be a finite number >= 0 (λ, the weight of the alignment "
                f"loss L_F), got {lam!r}"
            )
    return problems


def protocol_row(protocol: str, experiment: str, method: str, entry: Mapping[str, Any]) -> dict:
    """The table row (`dtail.eval.tables.table_3_3` / `table_4_3`) of one method's
    result.json entry: its evaluation's return (mean, std over episodes) and success (%)."""
    res = entry["learner" if protocol == DOMAIN_ADAPTATION else "target"]
    return {
        "experiment": experiment,
        "method": method,
        "return": (float(res["mean_return"]), float(res["std_return"])),
        "success": 100.0 * float(res["success_rate"]),
    }


def episodes_text(results: Mapping[str, Any], configured: int) -> str:
    """How many evaluation episodes the numbers of `results` come from, as they record it."""
    from dtail.pipeline import _episodes_text

    return _episodes_text(results, configured)
