"""What a TAIL-GAN checkpoint's learned reward prefers: its two parts on the target
demonstrations' rows and on fresh rollouts of the checkpoint's own policy.

    python benchmarks/tail_reward_parts.py runs/s17/tfreeze_s0/checkpoints/tail.pt --rollouts 2

For the checkpoint's networks as they are, prints the per-step mean of the source-likeness
reward softplus(ℓ_align) of the aligned D, of the target-demonstration reward softplus(ℓ_T)
of D_T, and of their mix (1 − β)·r_align + β·r_target (before the running normalization,
without the absorbing states' terms), over up to 4096 rows of the target demonstrations and
over ``--rollouts`` rollouts of the policy (stochastic, as in training; each `n_envs` ×
horizon steps), with those rollouts' true success (logged only; the reward never reads it).
A policy whose rollouts score below the demonstrations is not ahead of them on the learned
reward; one that scores above them while failing the task has found a hole in it.
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from dtail.agents import TAILGAN


def reward_parts(agent: TAILGAN, inputs: np.ndarray, actions: np.ndarray) -> dict[str, float]:
    """Per-step means of the two parts of TAIL-GAN's reward and their β-mix on rows of the
    agent's internal (padded, normalized) target inputs and actions."""
    r_align, r_target = agent._rewards_of(inputs, actions)
    mix = agent._mixed(r_align, r_target)
    out = {"r_align": float(np.mean(r_align)), "mix": float(np.mean(mix))}
    if r_target is not None:
        out["r_target"] = float(np.mean(r_target))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("checkpoint", help="a TAILGAN checkpoint (.pt)")
    ap.add_argument("--rollouts", type=int, default=2, help="policy rollouts to score (>= 1)")
    args = ap.parse_args()
    if args.rollouts < 1:
        ap.error(f"--rollouts must be >= 1, got {args.rollouts}")
    torch.set_num_threads(1)
    agent = TAILGAN.load(args.checkpoint)
    buf = agent.target.buffer
    assert buf is not None
    demo = buf.sample(min(4096, len(buf)))
    rows = [("target demonstrations", reward_parts(agent, demo.obs, demo.act), "")]
    for i in range(args.rollouts):
        ro = agent._roll_out(1)
        success = np.mean(ro.episode_successes) if ro.episode_successes else float("nan")
        parts = reward_parts(agent, ro.flat("inputs"), ro.flat("actions"))
        rows.append((f"policy rollout {i}", parts, f"  success {success:.2f}"))
    for name, parts, extra in rows:
        cols = "  ".join(f"{k} {v:.4f}" for k, v in parts.items())
        print(f"{name:<22} {cols}{extra}")
    agent.close()


if __name__ == "__main__":
    main()
