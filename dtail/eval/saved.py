"""Evaluate a saved agent or baseline: the checkpoint's own tasks, on the held-out
evaluation seeds of its training seed, as the experiment that wrote it did.

    python -m dtail.eval.saved runs/x/checkpoints/tail.pt             # every task it acts in
    python -m dtail.eval.saved runs/x/checkpoints/tail.pt --task 0 --sampled

With the defaults (100 deterministic episodes, base seed = the checkpoint's training seed)
a run's final policy gives the figure its ``result.json`` records for it; ``--sampled`` draws
the actions from the policy instead of taking its mean (or mode). The checkpoint's kind is
read from its header (`dtail.agents.core.checkpoint.checkpoint_format`), so any of GAIL,
DAIL-GAN, TAIL-GAN, DTAIL-GAN, BC, NFQI, NFQI + TA-TL and GAMA-PA loads; each is evaluated on
the tasks its policy is trained to act in (a TAIL-GAN's target; ``--task`` picks any task of
its set), with the physics it was trained with (``--env`` / ``--physics`` pick
another task for a policy of the same spaces).
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dtail.eval.evaluate import EvalResult, evaluate

__all__ = ["SAVED_KINDS", "EvalTarget", "eval_targets", "evaluate_saved", "load_saved"]

#: Checkpoint format → the class whose ``load`` reads it ("module:Class").
SAVED_KINDS: dict[str, str] = {
    "dtail.GAIL": "dtail.agents:GAIL",
    "dtail.DAILGAN": "dtail.agents:DAILGAN",
    "dtail.TAILGAN": "dtail.agents:TAILGAN",
    "dtail.DTAILGAN": "dtail.agents:DTAILGAN",
    "dtail.BC": "dtail.baselines:BC",
    "dtail.NFQI": "dtail.baselines:NFQI",
    "dtail.NFQITATL": "dtail.baselines:NFQITATL",
    "dtail.GAMAPA": "dtail.baselines:GAMAPA",
}


@dataclass(frozen=True)
class EvalTarget:
    """One task a saved model acts in: the env, its physics, and the ``task=`` its
    ``predict`` takes (None: a single-task model)."""

    env: str
    physics: Mapping[str, Any] | None
    task: int | None


def load_saved(path: str | os.PathLike[str]) -> Any:
    """The model saved at `path`, loaded by the class its header names.

    Raises:
        FileNotFoundError: no file at `path`.
        ValueError: no dtail checkpoint, a damaged one, or a kind `SAVED_KINDS` lacks.
    """
    from dtail.agents.core.checkpoint import checkpoint_format

    fmt = checkpoint_format(path)
    if fmt not in SAVED_KINDS:
        raise ValueError(
            f"{str(path)!r} is a {fmt!r} checkpoint; this tool evaluates "
            f"{', '.join(sorted(SAVED_KINDS))}"
        )
    module, name = SAVED_KINDS[fmt].split(":")
    return getattr(importlib.import_module(module), name).load(path)


def eval_targets(model: Any, *, acting: bool = True) -> list[EvalTarget]:
    """The tasks `model` acts in, each with the physics it was trained with: the tasks of
    an agent's or BC's task set that its policy is trained to act in (`acting_tasks`: a
    TAIL-GAN's target only; `acting=False`: every task of the set; a DAIL-GAN's set is its
    learner domain), the task of an NFQI, the target task of an NFQI + TA-TL, the learner
    domain of a GAMA-PA."""
    from dtail.agents.core.tasks import TaskSet

    tasks = getattr(model, "tasks", None)
    if isinstance(tasks, TaskSet):
        chosen = getattr(model, "acting_tasks", None) if acting else None
        return [_target(s.ref, s.index) for s in tasks if chosen is None or s.index in chosen]
    for owner in ("target_model", "y_slot"):  # NFQI + TA-TL, GAMA-PA
        if hasattr(model, owner):
            return [_target(getattr(model, owner).ref, None)]
    if hasattr(model, "ref"):  # NFQI
        return [_target(model.ref, None)]
    raise TypeError(f"cannot tell which task a {type(model).__name__} acts in")


def _target(ref: Any, task: int | None) -> EvalTarget:
    return EvalTarget(str(ref.name), dict(ref.physics) if ref.physics else None, task)


def evaluate_saved(
    path: str | os.PathLike[str],
    *,
    task: int | None = None,
    env: str | None = None,
    physics: Mapping[str, Any] | None = None,
    n_episodes: int = 100,
    seed: int | None = None,
    deterministic: bool = True,
) -> list[tuple[EvalTarget, EvalResult]]:
    """Loads `path` (`load_saved`) and evaluates it (`dtail.eval.evaluate`) on each task it
    acts in (`eval_targets`), or only on task index `task` (any task of its set: a
    TAIL-GAN's source too).

    Args:
        path: the checkpoint.
        task: evaluate only the model's task of this index (0 for a single-task model).
        env, physics: evaluate on this registered task / physics instead of the task's own
            (one task: `task`, or the model's only one).
        n_episodes: episodes per task.
        seed: the base of the evaluation seeds; None: the model's training seed (what the
            experiments evaluate on).
        deterministic: the policy's mean (mode) action; False: sampled actions.

    Returns:
        ``[(target, result), ...]`` in task order.

    Raises:
        ValueError: a `task` index the model does not have, `env` / `physics` without one
            task chosen, and everything `load_saved` / `evaluate` refuse.
    """
    model = load_saved(path)
    try:
        targets = eval_targets(model, acting=task is None)
        if task is not None:
            if isinstance(task, bool) or not 0 <= task < len(targets):
                raise ValueError(
                    f"task {task!r}: {str(path)!r} has task(s) "
                    + ", ".join(f"{i} ({t.env})" for i, t in enumerate(targets))
                )
            targets = [targets[task]]
        if env is not None or physics is not None:
            if len(targets) != 1:
                raise ValueError(
                    f"{str(path)!r} acts in {len(targets)} tasks: choose one with task= "
                    "before giving env= or physics="
                )
            (only,) = targets
            targets = [
                EvalTarget(
                    env or only.env,
                    dict(physics) if physics is not None else only.physics,
                    only.task,
                )
            ]
        base = int(getattr(model, "seed", 0)) if seed is None else seed
        return [
            (
                t,
                evaluate(
                    model,
                    t.env,
                    n_episodes=n_episodes,
                    seed=base,
                    physics=t.physics,
                    task=t.task,
                    deterministic=deterministic,
                ),
            )
            for t in targets
        ]
    finally:
        close = getattr(model, "close", None)
        if callable(close):
            close()


def main(argv: Sequence[str] | None = None) -> None:
    """One line per task: success and return ± std (or ``--json``)."""
    parser = argparse.ArgumentParser(prog="python -m dtail.eval.saved", description=__doc__)
    parser.add_argument("checkpoint", type=Path, help="a saved agent or baseline")
    parser.add_argument("--task", type=int, default=None, help="only the task of this index")
    parser.add_argument("--env", default=None, help="another registered task to act in")
    parser.add_argument(
        "--physics", type=json.loads, default=None, help="physics overrides, JSON: '{\"mass\": 1}'"
    )
    parser.add_argument("--episodes", type=int, default=100, help="episodes per task")
    parser.add_argument("--seed", type=int, default=None, help="base seed (default: training's)")
    parser.add_argument("--sampled", action="store_true", help="sample actions, not the mean")
    parser.add_argument("--json", action="store_true", help="print the results as JSON")
    args = parser.parse_args(argv)
    try:
        results = evaluate_saved(
            args.checkpoint,
            task=args.task,
            env=args.env,
            physics=args.physics,
            n_episodes=args.episodes,
            seed=args.seed,
            deterministic=not args.sampled,
        )
    except (FileNotFoundError, ValueError, TypeError) as e:
        raise SystemExit(f"dtail.eval.saved: {e}") from e
    if args.json:
        out = [
            {"env": t.env, "physics": t.physics, "task": t.task, **r.to_dict()} for t, r in results
        ]
        print(json.dumps(out, indent=1))
        return
    mode = "sampled" if args.sampled else "deterministic"
    for t, r in results:
        where = t.env + (f" {json.dumps(dict(t.physics), sort_keys=True)}" if t.physics else "")
        print(
            f"task {t.task if t.task is not None else 0} {where}: success "
            f"{100 * r.success_rate:.0f} %, return {r.mean_return:.1f} ± {r.std_return:.1f}, "
            f"{r.n_episodes} {mode} episodes"
        )


if __name__ == "__main__":
    main()
