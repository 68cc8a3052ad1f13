"""PPO + fine-tuning: source success before / after fine-tuning and target success after.

Trains `dtail.baselines.PPOFineTune` on the source task (true reward), evaluates both tasks,
fine-tunes on the target task, evaluates both again, and prints one JSON object. Evaluation:
100 deterministic episodes per task with `dtail.eval.evaluate` on the seeds
1_000_000 + 10_000 * seed + i of `dtail.eval.seeds` (disjoint from the training seeds, which
are seed + sub-env index).

    python benchmarks/baseline_finetune.py --source pendulum --target cartpole-continuous \
        --source-steps 100000 --target-steps 150000 --seed 0

(the defaults of every option are those of dtail/configs/baseline/ppo_finetune.yaml).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import time
from typing import Any

import numpy as np
import torch

from dtail.baselines import PPOFineTune
from dtail.baselines._evaluation import evaluate_episodes
from dtail.baselines._hyperparams import load_config


def _evaluate(model: PPOFineTune, task: str, n_episodes: int, seed: int) -> dict[str, Any]:
    """DESIGN §3 protocol: episode i resets with 1_000_000 + 10_000 * seed + i."""
    try:
        from dtail.eval import evaluate
    except ImportError:  # dtail.eval not installed: the baselines' own loop, same seeds
        result = evaluate_episodes(
            model,
            task,
            n_episodes=n_episodes,
            seed=1_000_000 + 10_000 * seed,
            predict_kwargs={"task": task},
        )
        out = dataclasses.asdict(result)
        out["evaluator"] = "dtail.baselines._evaluation"
    else:
        full = evaluate(model, task, n_episodes=n_episodes, seed=seed, task=task)
        out = {
            "task": task,
            "n_episodes": full.n_episodes,
            "first_seed": full.seeds[0],
            "success_rate": full.success_rate,
            "mean_return": full.mean_return,
            "std_return": full.std_return,
            "mean_length": float(np.mean(full.lengths)),
            "evaluator": "dtail.eval.evaluate",
        }
    out["success_pct"] = 100.0 * out["success_rate"]
    return out


def main(argv: list[str] | None = None) -> dict[str, Any]:
    config = load_config()  # dtail/configs/baseline/ppo_finetune.yaml
    budgets = config["total_timesteps"]
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--source", default=config["source"])
    parser.add_argument("--target", default=config["target"])
    parser.add_argument("--source-steps", type=int, default=budgets["source"])
    parser.add_argument("--target-steps", type=int, default=budgets["target"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--n-envs", type=int, default=config["n_envs"])
    parser.add_argument("--eval-episodes", type=int, default=100)
    parser.add_argument("--one-hot-task", action="store_true")
    parser.add_argument("--hyperparams", default=None, help="a YAML file of PPO overrides")
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    parser.add_argument("--save", default=None, help="save the fine-tuned model here")
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)

    start = time.perf_counter()
    model = PPOFineTune(
        args.source,
        args.target,
        seed=args.seed,
        n_envs=args.n_envs,
        hyperparams=args.hyperparams,
        one_hot_task=args.one_hot_task,
    )
    model.train_source(args.source_steps)
    t0 = time.perf_counter()
    source_before = _evaluate(model, args.source, args.eval_episodes, args.seed)
    target_before = _evaluate(model, args.target, args.eval_episodes, args.seed)
    eval_time = time.perf_counter() - t0
    model.train_target(args.target_steps)
    t0 = time.perf_counter()
    source_after = _evaluate(model, args.source, args.eval_episodes, args.seed)
    target_after = _evaluate(model, args.target, args.eval_episodes, args.seed)
    eval_time += time.perf_counter() - t0
    if args.save:
        model.save(args.save)

    src, tgt = model.records["source"], model.records["target"]
    result = {
        "baseline": "ppo_finetune",
        "source": args.source,
        "target": args.target,
        "seed": args.seed,
        "n_envs": args.n_envs,
        "one_hot_task": args.one_hot_task,
        "hyperparams": model.settings.raw,
        "budgets": {"source_steps": src.env_steps, "target_steps": tgt.env_steps},
        "wall_time_s": {
            "source_training": round(src.wall_time_s, 2),
            "target_training": round(tgt.wall_time_s, 2),
            "evaluation": round(eval_time, 2),
            "total": round(time.perf_counter() - start, 2),
        },
        "source_success_before_pct": source_before["success_pct"],
        "source_success_after_pct": source_after["success_pct"],
        "source_deterioration_pp": source_before["success_pct"] - source_after["success_pct"],
        "target_success_before_pct": target_before["success_pct"],
        "target_success_after_pct": target_after["success_pct"],
        "eval": {
            "episodes": args.eval_episodes,
            "seeds": f"1_000_000 + 10_000 * {args.seed} + i",
            "source_before": source_before,
            "target_before": target_before,
            "source_after": source_after,
            "target_after": target_after,
        },
        "machine": {
            "cpus": os.cpu_count(),
            "torch_threads": torch.get_num_threads(),
            "platform": platform.platform(),
            "python": platform.python_version(),
            "torch": torch.__version__,
        },
    }
    print(json.dumps(result, indent=2, default=repr))
    return result


if __name__ == "__main__":
    main()
