"""BC on the door demonstrations of Table 3.4, evaluated in the expert domain (door) and in the
learner domain (door-friction4): how much of BC's success the friction shift costs.

    DTAIL_CACHE=runs/cache python benchmarks/bc_door_shift.py

Reads the cached collections of `dtail experiment=dail_door_friction4 seed=<s>` (20 door
demonstrations of the scripted door expert per seed; run the experiment first), trains BC
as that experiment's BC row does (200 epochs, default config, seed s) and evaluates 100
deterministic episodes per domain on the held-out seeds of s.
"""

from __future__ import annotations

import os
from pathlib import Path

import torch

from dtail.baselines import BC
from dtail.data import load_demos
from dtail.eval import evaluate


def main() -> None:
    torch.set_num_threads(1)
    cache = Path(os.environ.get("DTAIL_CACHE", Path.home() / ".cache" / "dtail")) / "demos"
    print("seed | domain | success | mean return")
    for seed in (0, 1, 2):
        demos = load_demos(cache / f"door-adroit-seed{seed}-n20.npz")
        bc = BC("door", demos, seed=seed)
        bc.train(200)
        for env in ("door", "door-friction4"):
            r = evaluate(bc, env, n_episodes=100, seed=seed)
            print(
                f"{seed} | {env} | {100 * r.success_rate:.0f} % | {r.mean_return:.1f}", flush=True
            )


if __name__ == "__main__":
    main()
