"""Adaptation ablations of DTAIL-GAN from a saved source checkpoint (docs/results.md).

    python benchmarks/dtail_adapt_ablation.py LABEL RUN_DIR TARGET TARGET_DEMOS.npz \
        "dict(distill_weight=1.0)" STEPS [SCHEDULE]

Loads `RUN_DIR/checkpoints/source.pt` (written by the `dtail` pipeline job) and the target
demonstrations (the pipeline caches them under $DTAIL_CACHE/demos), overrides
DTAILGANConfig fields, adapts for STEPS env steps with the schedule (default `bernoulli`;
`never`, `forgetting_curve`) and prints the source and target
success on the curve seeds during adaptation and, at the end, on 50 curve-seed episodes —
never on the final evaluation seeds, so nothing is tuned on them.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path

import torch

from dtail.adaptation.schedules import make_schedule
from dtail.agents import DTAILGAN
from dtail.data import load_demos
from dtail.eval import curve_base_seed, evaluate


def main() -> None:
    torch.set_num_threads(1)
    label, run_dir, target, demos_path = sys.argv[1], Path(sys.argv[2]), sys.argv[3], sys.argv[4]
    overrides, steps = sys.argv[5], sys.argv[6]
    schedule_name = sys.argv[7] if len(sys.argv) > 7 else "bernoulli"
    agent = DTAILGAN.load(run_dir / "checkpoints" / "source.pt", verbose=0)
    agent.config = dataclasses.replace(agent.config, **eval(overrides, {"dict": dict}))
    target_demos = load_demos(demos_path)
    t0 = time.time()
    agent.adapt(
        target,
        target_demos,
        schedule=make_schedule(schedule_name, seed=agent.seed),
        total_timesteps=int(steps),
    )
    curve = [
        (h["env_steps"], h["role"][0], round(h["success"], 2), round(h["return"]))
        for h in agent.history
        if h["phase"] == "adapt"
    ]
    final = {
        s.ref.name: evaluate(
            agent, s.ref.name, n_episodes=50, seed=curve_base_seed(agent.seed), task=s.index
        ).success_rate
        for s in agent.slots
    }
    print(label, f"{time.time() - t0:.0f}s", "final(curve seeds, 50 ep):", final, flush=True)
    print("  curve:", curve, flush=True)


if __name__ == "__main__":
    main()
