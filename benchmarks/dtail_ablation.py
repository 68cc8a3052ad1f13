"""Source-training ablations of DTAIL-GAN on Pendulum (docs/results.md).

    python benchmarks/dtail_ablation.py LABEL "dict(gen_adv_weight=0.0)" 240000 [SEED]

Trains on Pendulum from 30 demonstrations of the hand-written swing-up controller in
tests/agents/controllers.py and prints the success of 10 deterministic curve-seed episodes
every 10 iterations (16k env steps). The common settings are those of the ablation table;
the second argument overrides any DTAILGANConfig field.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "agents"))

from controllers import collect

from dtail.agents import DTAILGAN, DTAILGANConfig


def main() -> None:
    torch.set_num_threads(1)
    label, overrides, steps = sys.argv[1], sys.argv[2], int(sys.argv[3])
    seed = int(sys.argv[4]) if len(sys.argv) > 4 else 0
    over = eval(overrides, {"dict": dict})
    base = {
        "gamma": 0.9,
        "lr": 1e-3,
        "batch_size": 64,
        "disc_lr": 1e-4,
        "eval_every": 10,
        "eval_episodes": 10,
    }
    agent = DTAILGAN(
        "pendulum",
        collect("pendulum", 30, 0),
        config=DTAILGANConfig(**{**base, **over}),
        seed=seed,
        verbose=0,
    )
    t0 = time.time()
    agent.train(steps)
    curve = [(h["env_steps"], round(h["success"], 2)) for h in agent.history]
    print(label, f"{time.time() - t0:.0f}s", curve, flush=True)


if __name__ == "__main__":
    main()
