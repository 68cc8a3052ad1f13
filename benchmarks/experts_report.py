"""Reproduces the expert measurements of docs/experts.md and prints them as a table.

    python benchmarks/experts_report.py                       # everything (~20 min, 2 cores)
    python benchmarks/experts_report.py --only ppo            # the four PPO experts
    python benchmarks/experts_report.py --only scripted,mpc --mpc-episodes 3
    python benchmarks/experts_report.py --only adroit --adroit-episodes 100 --cross
    python benchmarks/experts_report.py --only adroit --adroit-tasks hammer,hammer-mass1 \
        --adroit-episodes 100 --cross --replay   # the hammer's reference replay, ~1 min
    python benchmarks/experts_report.py --only mpc --mpc-tasks hammer,hammer-mass1 \
        --mpc-episodes 100 --mpc-seed 10000 --cross       # hammer: ~1 min per episode
    python benchmarks/experts_report.py --json experts.json   # also write the rows

Single process, torch on one thread, one training or collection at a time.

- ``ppo``: `train_expert(task, seed=SEED)` with the tuned budget of
  ``dtail/configs/expert/tuned/ppo.yaml`` for cartpole, cartpole-continuous, pendulum,
  acrobot; then `evaluate_expert` over 100 deterministic episodes seeded 10000..10099
  (training envs start from seeds SEED..SEED+n_envs-1, so the two never share a seed).
- ``scripted``: Meta-World's scripted policies on window-open and window-close, 50 episodes
  each, seeded 0..49 (`evaluate_expert`).
- ``mpc``: the MPPI expert (tuned settings of ``tuned/mpc.yaml``) on door and hammer (and,
  with ``--variants``, door-friction4 and hammer-mass1), ``--mpc-episodes`` episodes seeded
  100.. (``--mpc-seed``; ``--mpc-tasks`` picks the tasks) — the planner's cost is the wall
  time per episode. With ``--cross``, also each variant acted in while planning in its base
  task's physics and the reverse (``MPPIConfig.plan_task``: is the domain shift real?).
- ``adroit``: the scripted door controller (``tuned/adroit.yaml``) on door and
  door-friction4 and the hammer's reference replay (`dtail.experts.AdroitHammerExpert`) on
  hammer and hammer-mass1 (``--adroit-tasks`` picks them; default door, door-friction4),
  ``--adroit-episodes`` (100) episodes seeded 10000..; with ``--cross``, also the expert
  built for one task of a pair acting in the other (the door's parameters; the hammer's
  references, checked in the acting env's model). ``--replay`` adds the hammer rows with
  ``verify=0`` (the best-covering reference replayed without the simulated check).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
import warnings
from pathlib import Path
from typing import Any

PPO_TASKS = ("cartpole", "cartpole-continuous", "pendulum", "acrobot")
SCRIPTED_TASKS = ("window-open", "window-close")
MPC_TASKS = ("door", "hammer")
MPC_VARIANTS = ("door-friction4", "hammer-mass1")
EVAL_SEED = 10_000


def _machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, {platform.system()}"


def _ppo(seed: int, episodes: int) -> list[dict[str, Any]]:
    from dtail.experts import evaluate_expert, train_expert, training_settings

    rows = []
    for task in PPO_TASKS:
        settings = training_settings(task, algo="ppo")
        model = train_expert(task, algo="ppo", seed=seed, progress_bar=False)
        result = evaluate_expert(model, task, n_episodes=episodes, seed=EVAL_SEED)
        rows.append(
            {
                "expert": "ppo",
                "task": task,
                "budget": f"{settings.total_timesteps} steps",
                "train_s": float(model.dtail_train_seconds),
                **result,
            }
        )
        _print_row(rows[-1])
    return rows


def _scripted(episodes: int) -> list[dict[str, Any]]:
    from dtail.experts import evaluate_expert, scripted_expert

    rows = []
    for task in SCRIPTED_TASKS:
        result = evaluate_expert(scripted_expert(task), task, n_episodes=episodes, seed=0)
        rows.append({"expert": "scripted", "task": task, "budget": "-", "train_s": 0.0, **result})
        _print_row(rows[-1])
    return rows


def _mpc(
    seed: int, episodes: int, tasks: tuple[str, ...], first_seed: int, cross: bool
) -> list[dict[str, Any]]:
    from dtail.envs import get_task
    from dtail.experts import evaluate_expert, mpc_expert

    runs = [(task, None) for task in tasks]
    if cross:  # plan in the base task's physics while acting in the variant, and the reverse
        for task in tasks:
            base = get_task(task).variant_of
            if base is not None:
                runs += [(task, base), (base, task)]
    rows = []
    for task, plan_task in runs:
        expert = mpc_expert(task, seed=seed, plan_task=plan_task)
        cfg = expert.config
        result = evaluate_expert(expert, task, n_episodes=episodes, seed=first_seed)
        budget = f"H={cfg.horizon}, K={cfg.n_samples}, {cfg.reward} reward"
        if plan_task is not None:
            budget += f", planning in {plan_task}"
        rows.append({"expert": "mpc", "task": task, "budget": budget, "train_s": 0.0, **result})
        _print_row(rows[-1])
    return rows


ADROIT_PAIRS = {"door": "door-friction4", "hammer": "hammer-mass1"}


def _adroit(
    episodes: int, cross: bool, tasks: list[str], replay: bool = False
) -> list[dict[str, Any]]:
    from dtail.experts import adroit_expert, evaluate_expert

    runs = [(task, task) for task in tasks]
    if cross:  # the expert built for one task of a pair acting in the other
        pairs = {**ADROIT_PAIRS, **{v: k for k, v in ADROIT_PAIRS.items()}}
        runs += [(task, pairs[task]) for task in tasks if task in pairs]
    rows = []
    for built_for, task in runs:
        variants = [{}]
        if replay and built_for.startswith("hammer"):
            variants.append({"verify": 0})
        for params in variants:
            result = evaluate_expert(
                adroit_expert(built_for, **params), task, n_episodes=episodes, seed=EVAL_SEED
            )
            what = "references" if built_for.startswith("hammer") else "parameters"
            budget = f"{what} of {built_for}" + (", replay only" if params else "")
            rows.append(
                {"expert": "adroit", "task": task, "budget": budget, "train_s": 0.0, **result}
            )
            _print_row(rows[-1])
    return rows


def _print_row(row: dict[str, Any]) -> None:
    print(
        f"  {row['expert']:<9} {row['task']:<20} success {100 * row['success_rate']:5.1f}% "
        f"return {row['return_mean']:9.2f} ± {row['return_std']:7.2f}  "
        f"train {row['train_s']:6.1f} s  {row['seconds_per_episode']:6.2f} s/episode",
        flush=True,
    )


def markdown(rows: list[dict[str, Any]]) -> str:
    """The rows as the Markdown table of docs/experts.md."""
    lines = [
        "| expert | task | budget | train wall time | episodes (seeds) | success | return "
        "(mean ± std) | s / episode |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        seeds = f"{r['seed']}..{r['seed'] + r['episodes'] - 1}"
        train = f"{r['train_s']:.0f} s" if r["train_s"] else "-"
        lines.append(
            f"| {r['expert']} | {r['task']} | {r['budget']} | {train} | {r['episodes']} "
            f"({seeds}) | {100 * r['success_rate']:.0f}% | {r['return_mean']:.1f} ± "
            f"{r['return_std']:.1f} | {r['seconds_per_episode']:.2f} |"
        )
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--only", default="ppo,scripted,mpc,adroit", help="comma-separated groups")
    parser.add_argument("--seed", type=int, default=0, help="training / planner seed")
    parser.add_argument("--eval-episodes", type=int, default=100)
    parser.add_argument("--scripted-episodes", type=int, default=50)
    parser.add_argument("--mpc-episodes", type=int, default=3)
    parser.add_argument("--mpc-seed", type=int, default=100, help="first MPC episode seed")
    parser.add_argument("--mpc-tasks", default=None, help="comma-separated (default: door, hammer)")
    parser.add_argument("--adroit-episodes", type=int, default=100)
    parser.add_argument(
        "--adroit-tasks", default="door,door-friction4", help="comma-separated (adroit group)"
    )
    parser.add_argument("--replay", action="store_true", help="hammer rows with verify=0 too")
    parser.add_argument("--variants", action="store_true", help="also door-friction4 etc.")
    parser.add_argument("--cross", action="store_true", help="shift checks (mpc, adroit)")
    parser.add_argument("--json", type=Path, default=None, help="write the rows as JSON here")
    args = parser.parse_args()
    groups = {g.strip() for g in args.only.split(",") if g.strip()}
    unknown = groups - {"ppo", "scripted", "mpc", "adroit"}
    if unknown:
        parser.error(f"unknown group(s) {sorted(unknown)}; expected ppo, scripted, mpc, adroit")

    import torch

    torch.set_num_threads(1)
    warnings.filterwarnings("ignore", message=".*Constant\\(s\\) may be too high.*")
    print(f"machine: {_machine()}; python {platform.python_version()}; torch {torch.__version__}")
    start = time.perf_counter()
    rows: list[dict[str, Any]] = []
    if "ppo" in groups:
        rows += _ppo(args.seed, args.eval_episodes)
    if "scripted" in groups:
        rows += _scripted(args.scripted_episodes)
    if "mpc" in groups:
        tasks = MPC_TASKS + (MPC_VARIANTS if args.variants else ())
        if args.mpc_tasks:
            tasks = tuple(t.strip() for t in args.mpc_tasks.split(",") if t.strip())
        rows += _mpc(args.seed, args.mpc_episodes, tasks, args.mpc_seed, args.cross)
    if "adroit" in groups:
        tasks = [t for t in args.adroit_tasks.split(",") if t]
        rows += _adroit(args.adroit_episodes, args.cross, tasks, args.replay)
    print()
    print(markdown(rows))
    print(f"\ntotal wall time {time.perf_counter() - start:.0f} s")
    if args.json is not None:
        payload = {"machine": _machine(), "rows": rows}
        args.json.write_text(json.dumps(payload, indent=2, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
