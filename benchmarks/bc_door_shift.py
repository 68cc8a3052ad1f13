"""BC on the door demonstrations of Table 3.4, evaluated in the expert domain (door) and in the
learner domain (door-friction4): how much of BC's success the friction shift costs.

    DTAIL_CACHE=runs/cache python benchmarks/bc_door_shift.py

Reads the cached collections of `dtail experiment=dail_door_friction4 seed=<s>` (20 door
demonstrations of the scripted door expert per seed; run the experiment first), trains BC
as that experiment's BC row does (the Adroit settings, dtail/configs/baseline/bc_adroit.yaml;
`--agents-network`: the agents' 64-64 tanh network for 200 epochs, the row's settings before
session 12; seed s) and evaluates 100 deterministic episodes per domain on the held-out
seeds of s.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import torch
from bc_adroit_settings import adroit_bc_settings

from dtail.baselines import BC
from dtail.data import load_demos
from dtail.eval import evaluate


def main() -> None:
    torch.set_num_threads(1)
    cache = Path(os.environ.get("DTAIL_CACHE", Path.home() / ".cache" / "dtail")) / "demos"
    if "--agents-network" in sys.argv[1:]:
        epochs, config = 200, {}
    else:
        epochs, config = adroit_bc_settings()
    print("seed | domain | success | mean return")
    for seed in (0, 1, 2):
        demos = load_demos(cache / f"door-adroit-seed{seed}-n20.npz")
        bc = BC("door", demos, config=config, seed=seed)
        bc.train(epochs)
        for env in ("door", "door-friction4"):
            r = evaluate(bc, env, n_episodes=100, seed=seed)
            print(
                f"{seed} | {env} | {100 * r.success_rate:.0f} % | {r.mean_return:.1f}", flush=True
            )


if __name__ == "__main__":
    main()
