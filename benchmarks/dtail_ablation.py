"""Source-training ablations of DTAIL-GAN on Pendulum (docs/results.md).

    python benchmarks/dtail_ablation.py LABEL "dict(gen_adv_weight=0.0)" 240000 [SEED] \
        [--demos DEMOS.npz] [--eval-every 10] [--eval-episodes 10]

Trains on Pendulum from 30 demonstrations — of the hand-written swing-up controller in
tests/agents/controllers.py, or the file given with --demos (the pipeline caches its PPO
experts' demonstrations under $DTAIL_CACHE/demos) — and prints the success of the
deterministic curve-seed evaluations during training (never the final evaluation seeds) and
the stability check of `dtail.eval.collapse_check`. The common settings are those of the
ablation tables; the second argument overrides any DTAILGANConfig field.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "agents"))

from controllers import collect

from dtail.agents import DTAILGAN, DTAILGANConfig
from dtail.data import load_demos
from dtail.eval import collapse_check


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("label")
    parser.add_argument("overrides", help='DTAILGANConfig fields, e.g. "dict(lr=3e-4)"')
    parser.add_argument("steps", type=int)
    parser.add_argument("seed", type=int, nargs="?", default=0)
    parser.add_argument("--demos", type=Path, default=None)
    parser.add_argument("--eval-every", type=int, default=10)
    parser.add_argument("--eval-episodes", type=int, default=10)
    args = parser.parse_args()
    torch.set_num_threads(1)
    base = {
        "gamma": 0.9,
        "lr": 1e-3,
        "batch_size": 64,
        "disc_lr": 1e-4,
        "eval_every": args.eval_every,
        "eval_episodes": args.eval_episodes,
    }
    demos = load_demos(args.demos) if args.demos else collect("pendulum", 30, 0)
    agent = DTAILGAN(
        "pendulum",
        demos,
        config=DTAILGANConfig(**{**base, **eval(args.overrides, {"dict": dict})}),
        seed=args.seed,
        verbose=0,
    )
    t0 = time.time()
    agent.train(args.steps)
    curve = [(h["env_steps"], round(h["success"], 2), round(h["return"])) for h in agent.history]
    check = collapse_check(agent.history)["pendulum"]
    below = len(check["violations"])
    print(
        args.label,
        f"seed {args.seed}",
        f"{time.time() - t0:.0f}s",
        f"first >= 95 % at {check['reached_at']},",
        f"{below} later evaluations < 90 %,",
        f"mean {sum(c[1] for c in curve) / len(curve):.2f}",
        flush=True,
    )
    print("  curve:", curve, flush=True)


if __name__ == "__main__":
    main()
