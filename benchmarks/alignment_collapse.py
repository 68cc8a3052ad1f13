"""Does TAIL-GAN's aligned discriminator learn anything? Its BCE, L_F and F's feature spread
over a Pendulum → CartPole (continuous) run from controller demonstrations.

    python benchmarks/alignment_collapse.py --steps 200000                   # ours preset
    python benchmarks/alignment_collapse.py --steps 100000 --feature-spread 1

The demonstrations come from the scripted controllers of the tests
(`tests/agents/controllers.py`: 30 Pendulum, 15 CartPole-continuous episodes, seed 0), so the
script needs no trained expert. The agent has the `agent=tail_gan` preset's settings (read
from its YAML: TRPO, β 0.5, normalized pairing, reward normalization, absorbing states) with
`--lam` and `--feature-spread` (μ) as given; it prints every tenth iteration's D BCE
(`disc/loss`; 2 ln 2 = 1.386 is chance), F's adversarial term, L_F, F's mean per-feature std
(`align/feature_std`), D_T's BCE and the rollouts' true return (logged only). One thread.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch
from omegaconf import OmegaConf

from dtail.agents import TAILGAN
from dtail.cli import config_dir

KEYS = (
    "disc/loss",
    "align/feature_adv",
    "align/L_F",
    "align/feature_std",
    "target_disc/loss",
    "rollout/true_return",
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=200_000, help="target env steps (> 0)")
    ap.add_argument("--lam", type=float, default=1.0, help="λ, L_F's weight (>= 0)")
    ap.add_argument("--feature-spread", type=float, default=0.0, help="μ, F's variance floor")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    if args.steps <= 0:
        ap.error(f"--steps must be > 0, got {args.steps}")
    sys.path.insert(0, str(Path(__file__).parents[1] / "tests" / "agents"))
    from controllers import collect  # the tests' scripted controllers

    torch.set_num_threads(1)
    s, t = "pendulum", "cartpole-continuous"
    preset = OmegaConf.to_container(OmegaConf.load(config_dir() / "agent" / "tail_gan.yaml"))
    assert isinstance(preset, dict)
    preset.pop("defaults", None)
    config = {**preset, "lam": args.lam, "feature_spread": args.feature_spread, "eval_every": 0}
    agent = TAILGAN(
        s, collect(s, 30, args.seed), t, collect(t, 15, args.seed), config=config, seed=args.seed
    )
    log: list[dict[str, float]] = []
    agent.train(args.steps, callback=lambda a, stats: log.append(stats) and None)
    every = max(1, len(log) // 10)
    print("iteration  " + "  ".join(k.split("/")[-1] for k in KEYS))
    for i in [*range(0, len(log), every), len(log) - 1]:
        print(f"{i:9d}  " + "  ".join(f"{log[i].get(k, float('nan')):.3f}" for k in KEYS))
    agent.close()


if __name__ == "__main__":
    main()
