"""Does DAIL-GAN's adversarial phase keep a BC-fitted π_L? (Door → Door (friction 4).)

    DTAIL_CACHE=runs/cache python benchmarks/dail_bc_init.py --pretrain-epochs 1000 --steps 16384

Reads the cached 20 door demonstrations of `dtail experiment=dail_door_friction4 seed=0`
(run it first). Builds DAIL-GAN with the Adroit BC network (256-256 → 64 → 256, ReLU), the
anchor (`ppo_bc_weight`) and `anchor_pretrain_lr_schedule: linear`, pre-trains π_L once and
scores it; then, for each variant (overrides of the DAIL-GAN config), copies the
pre-trained π_L into a fresh agent, trains `--steps` env steps and scores it again. Scores:
success and mean return over `--episodes` deterministic door-friction4 episodes of the
tuning base seed 50 (no reported run evaluates on it).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import torch

from dtail.agents import DAILGAN
from dtail.data import load_demos
from dtail.eval import evaluate

BASE = {
    "size": "high",
    "learner": "ppo",
    "ppo_bc_weight": 20.0,
    "anchor_pretrain_lr_schedule": "linear",
    "learner_obs_norm": "expert",
    "embedding_hidden": [256, 256],
    "generator_hidden": [256],
    "activation": "relu",
}
VARIANTS = [
    {},
    {"log_std_init": -2.0},
    {"log_std_init": -2.0, "lr": 3e-5},
    {"log_std_init": -2.0, "ppo_bc_weight": 200.0},
]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--pretrain-epochs", type=int, default=1000)
    p.add_argument("--steps", type=int, default=16384, help="env steps per variant")
    p.add_argument("--episodes", type=int, default=20)
    args = p.parse_args()
    torch.set_num_threads(1)
    cache = Path(os.environ.get("DTAIL_CACHE", Path.home() / ".cache" / "dtail"))
    demos = load_demos(cache / "demos" / "door-adroit-seed0-n20.npz")
    door, shifted = {"name": "door"}, {"name": "door-friction4"}

    def score(agent: DAILGAN) -> str:
        r = evaluate(agent, "door-friction4", n_episodes=args.episodes, seed=50)
        return f"{100 * r.success_rate:.0f} % | {r.mean_return:.1f}"

    base = {**BASE, "anchor_pretrain_epochs": args.pretrain_epochs}
    t0 = time.perf_counter()
    ref = DAILGAN(door, demos, shifted, config=base, seed=0, verbose=0)
    ref._pretrain_bc(0)
    print(
        f"pre-trained ({args.pretrain_epochs} epochs, {time.perf_counter() - t0:.0f} s) | "
        f"{score(ref)}",
        flush=True,
    )
    weights = {
        k: v for k, v in ref.policy.state_dict().items() if "log_std" not in k and "critic" not in k
    }
    for variant in VARIANTS:
        agent = DAILGAN(door, demos, shifted, config={**base, **variant}, seed=0, verbose=0)
        agent.policy.load_state_dict(weights, strict=False)
        agent.bc_pretrained = True
        agent.train(args.steps)
        print(f"{json.dumps(variant)} after {args.steps} steps | {score(agent)}", flush=True)


if __name__ == "__main__":
    main()
