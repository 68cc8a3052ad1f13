"""Rust-backed losses (forward + backward) against their pure-torch references on CPU:
contrastive_cosine on 256 × 64, bce_with_logits on 512."""

from __future__ import annotations

from typing import Any

import torch
import torch.nn.functional as F
from _timing import compare, fmt, report


def run(repeats: int = 5) -> list[dict[str, object]]:
    from dtail import losses

    torch.manual_seed(0)
    z = torch.randn(256, 64, requires_grad=True)
    zo = torch.randn(256, 64)
    same = torch.rand(256) < 0.5

    def ours_c() -> None:
        losses.contrastive_cosine(z, zo, same).backward()

    def torch_c() -> None:
        sign = torch.where(same, -1.0, 1.0)
        (sign * F.cosine_similarity(z, zo.detach(), dim=1)).mean().backward()

    times = compare(
        {"dtail contrastive_cosine": ours_c, "torch reference": torch_c}, repeats=repeats
    )
    rows = report(
        "contrastive_cosine fwd+bwd, 256 × 64",
        times,
        "dtail contrastive_cosine",
        {"torch reference": 4},
    )

    logits = torch.randn(512, requires_grad=True)
    targets = (torch.rand(512) < 0.5).float()

    def ours_b() -> None:
        losses.bce_with_logits(logits, targets).backward()

    def torch_b() -> None:
        F.binary_cross_entropy_with_logits(logits, targets).backward()

    times = compare(
        {
            "dtail bce_with_logits": ours_b,
            "torch reference": torch_b,
            "empty autograd.Function": lambda: _Empty.apply(logits).backward(),
            "logits.sum().backward()": lambda: logits.sum().backward(),
        },
        repeats=repeats,
    )
    rows += report(
        "bce_with_logits fwd+bwd, 512", times, "dtail bce_with_logits", {"torch reference": 2}
    )
    floor = times["empty autograd.Function"]
    native = times["logits.sum().backward()"]
    print(
        f"  floor: an autograd.Function that computes nothing (it allocates its 0-d output "
        f"and a zero gradient) costs {fmt(floor).strip()} forward + backward; the torch "
        f"reference costs {times['torch reference'] / floor:.2f}× that, dtail's BCE "
        f"{times['dtail bce_with_logits'] / floor:.2f}×.\n"
        f"  The cheapest graph torch can run at all, logits.sum().backward() (one native "
        f"node), costs {fmt(native).strip()}, and the torch reference "
        f"{times['torch reference'] / native:.2f}× that: a BCE 2× faster than torch's "
        f"would have to cost {times['torch reference'] / 2 / native:.2f}× a bare sum."
    )
    return rows


class _Empty(torch.autograd.Function):
    """The cheapest possible custom Function: a precomputed zero gradient, no work."""

    @staticmethod
    def forward(ctx: Any, x: torch.Tensor) -> torch.Tensor:
        ctx.grad = torch.zeros_like(x)
        return x.new_zeros(())

    @staticmethod
    def backward(ctx: Any, grad_out: torch.Tensor) -> torch.Tensor:
        return ctx.grad


if __name__ == "__main__":
    run()
