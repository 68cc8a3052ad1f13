"""dtail.mlp_forward of a 39-64-64-4 tanh MLP against torch's forward under no_grad, at
batch 8 (one rollout step of 8 envs) and 4096, plus the crossover sweep that sets
`dtail.features.RUST_MLP_MAX_WORK`."""

from __future__ import annotations

import sys

import torch
from _timing import compare, fmt, report
from torch import nn


def _torch_forward(m: nn.Module, x: torch.Tensor) -> torch.Tensor:
    with torch.no_grad():
        return m(x)


def run(repeats: int = 5, sweep: bool = False) -> list[dict[str, object]]:
    import dtail

    torch.manual_seed(0)
    mlp = nn.Sequential(
        nn.Linear(39, 64), nn.Tanh(), nn.Linear(64, 64), nn.Tanh(), nn.Linear(64, 4)
    )
    rows = []
    for batch, target in ((8, 3.0), (4096, 1.0)):
        x = torch.randn(batch, 39)
        times = compare(
            {
                "dtail.mlp_forward": lambda x=x: dtail.mlp_forward(x, mlp),
                "torch forward (no_grad)": lambda x=x: _torch_forward(mlp, x),
            },
            repeats=repeats,
        )
        rows += report(
            f"MLP 39-64-64-4 tanh, batch {batch}",
            times,
            "dtail.mlp_forward",
            {"torch forward (no_grad)": target},
        )
    if sweep:
        print("\n== crossover sweep (rust backend vs torch)")
        for batch in (16, 64, 256, 512, 1024, 2048, 4096, 16384):
            x = torch.randn(batch, 39)
            t = compare(
                {
                    "rust": lambda x=x: dtail.mlp_forward(x, mlp, backend="rust"),
                    "torch": lambda x=x: _torch_forward(mlp, x),
                },
                repeats=3,
                min_time=0.02,
            )
            work = batch * dtail.features.compile_mlp(mlp).flops_per_row
            print(
                f"  batch {batch:5d} (work {work:>9,}): rust {fmt(t['rust'])}  "
                f"torch {fmt(t['torch'])}  torch/rust {t['torch'] / t['rust']:.2f}×"
            )
    return rows


if __name__ == "__main__":
    run(sweep="--sweep" in sys.argv)
