"""Is it F or D that stays flat? A probe of a saved DAIL-GAN's feature alignment.

    python benchmarks/feature_probe.py runs/x/checkpoints/dail.pt [more.pt ...] [--rows 4000]

For each checkpoint: `--rows` expert demonstration rows and as many rows of the learner's
last rollouts (the replay the checkpoint carries), drawn as the agent's own update draws
them (`aligned_batch`). It prints the run's own D on F's features of those rows (accuracy,
mean ± std of its logits on each side), F's mean per-feature std on each side, and the
held-out accuracy of a fresh 64-64 tanh classifier (no gradient penalty, Adam 1e-3, 2000
steps of 256 rows, inputs standardized; half the rows to fit, half to score) on F's
features, on the raw (s, a) rows, on s alone and on a alone (the raw ones only where both
domains have the same spaces, as Table 3.4's shifts). A fresh classifier that
separates F's features where the run's D does not points at D's training; one that
cannot points at F. One thread, seed 0; about 15 s per checkpoint (here, beside two
trainings).
"""

from __future__ import annotations

import argparse

import numpy as np
import torch
from torch import nn

from dtail.agents import DAILGAN
from dtail.agents.core.alignment import DomainSpec, aligned_batch
from dtail.agents.core.networks import build_mlp
from dtail.eval.saved import load_saved


def fresh_accuracy(pos: torch.Tensor, neg: torch.Tensor, *, steps: int = 2000) -> float:
    """Held-out accuracy of a fresh 64-64 classifier telling `pos` rows from `neg` rows."""
    torch.manual_seed(0)
    n = min(len(pos), len(neg))
    x = torch.cat([pos[:n], neg[:n]])
    y = torch.cat([torch.ones(n), torch.zeros(n)])
    order = torch.randperm(2 * n)
    fit, score = order[:n], order[n:]
    x = (x - x[fit].mean(0)) / (x[fit].std(0) + 1e-6)
    net = build_mlp(x.shape[1], (64, 64), 1)
    opt = torch.optim.Adam(net.parameters(), 1e-3)
    for _ in range(steps):
        b = fit[torch.randint(len(fit), (256,))]
        loss = nn.functional.binary_cross_entropy_with_logits(net(x[b]).squeeze(-1), y[b])
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():
        return float(((net(x[score]).squeeze(-1) > 0).float() == y[score]).float().mean())


def probe(path: str, rows: int) -> None:
    """Print the probe's lines for the DAIL-GAN checkpoint at `path`."""
    agent = load_saved(path)
    if not isinstance(agent, DAILGAN):
        raise SystemExit(f"{path}: a {type(agent).__name__} checkpoint, not a DAIL-GAN one")
    e, a, *_ = aligned_batch(
        agent.expert.buffer,
        agent._replays[0],
        batch_size=rows,
        expert=DomainSpec.of(agent.expert),
        learner=DomainSpec.of(agent.learner),
        pairing=agent.config.pairing,
        rng=np.random.default_rng(0),
    )

    def t(x: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(np.asarray(x), dtype=torch.float32)

    nets = agent.alignment
    expert, learner = (t(e.obs), t(e.act), 0), (t(a.obs), t(a.act), nets.learner)
    with torch.no_grad():
        f_e, f_a = nets.feature(*expert), nets.feature(*learner)
        l_e, l_a = nets.disc(f_e).reshape(-1), nets.disc(f_a).reshape(-1)
    acc = nets.accuracy(expert, learner)
    print(path)
    print(
        f"  the run's D: accuracy {acc:.3f}; logits expert {l_e.mean():.3f} ± {l_e.std():.3f}, "
        f"learner {l_a.mean():.3f} ± {l_a.std():.3f}"
    )
    print(f"  F's per-feature std: expert {f_e.std(0).mean():.2f}, learner {f_a.std(0).mean():.2f}")
    sides = [("F's features", f_e, f_a)]
    if e.obs.shape[1] == a.obs.shape[1] and e.act.shape[1] == a.act.shape[1]:
        raw_e = torch.cat([t(e.obs), t(e.act)], 1)
        raw_a = torch.cat([t(a.obs), t(a.act)], 1)
        sides += [
            ("raw (s, a)", raw_e, raw_a),
            ("s alone", t(e.obs), t(a.obs)),
            ("a alone", t(e.act), t(a.act)),
        ]
    else:
        print("  (the domains' spaces differ: no probe on the raw rows)")
    for name, pos, neg in sides:
        print(f"  a fresh D on {name}: held-out accuracy {fresh_accuracy(pos, neg):.3f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoints", nargs="+", help="DAIL-GAN checkpoints (dail.pt)")
    parser.add_argument("--rows", type=int, default=4000, help="rows per side")
    args = parser.parse_args()
    torch.set_num_threads(1)
    for path in args.checkpoints:
        probe(path, args.rows)


if __name__ == "__main__":
    main()
