"""Loss functions whose forward and backward run in Rust for CPU float32 tensors.

Each loss is a `torch.autograd.Function`: for contiguous CPU float32 inputs the Rust kernel
computes the value and the gradient in one pass; otherwise (GPU, float64, non-contiguous)
the pure-torch reference below is used. Both agree within 1e-5 in values and gradients.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from dtail import _rust

__all__ = [
    "bce_with_logits",
    "bce_with_logits_reference",
    "contrastive_cosine",
    "contrastive_cosine_reference",
    "feature_distance",
    "feature_distance_reference",
]


_F32 = torch.float32


def _rust_ok(a: torch.Tensor, b: torch.Tensor) -> bool:
    return (
        a.dtype is _F32
        and b.dtype is _F32
        and a.is_cpu
        and b.is_cpu
        and a.is_contiguous()
        and b.is_contiguous()
    )


def _scaled(grad: torch.Tensor, grad_out: torch.Tensor) -> torch.Tensor:
    """`grad · grad_out`, skipping the multiplication for the usual upstream gradient of 1.

    The gradients are constants computed in the forward pass, so a second derivative
    through them would silently be zero: a double backward is refused instead.
    """
    if torch.is_grad_enabled():
        raise RuntimeError(
            "dtail.losses run their backward in Rust and support no double backward "
            "(create_graph=True); use the *_reference functions for higher-order gradients"
        )
    return grad if grad_out.item() == 1.0 else grad * grad_out


def _check_pair(a: torch.Tensor, b: torch.Tensor, name_a: str, name_b: str) -> None:
    if a.ndim != 2:
        raise ValueError(f"{name_a} must have shape (batch, dim), got {tuple(a.shape)}")
    if a.shape != b.shape:
        raise ValueError(
            f"{name_b} must have the shape of {name_a} {tuple(a.shape)}, got {tuple(b.shape)}"
        )
    if a.shape[0] == 0:
        raise ValueError(f"{name_a} must hold at least one row")
    if a.shape[1] == 0:
        raise ValueError(f"{name_a} must have at least one column")


# --- contrastive cosine ---------------------------------------------------------------


def contrastive_cosine_reference(
    z: torch.Tensor, z_other: torch.Tensor, same_task: torch.Tensor, eps: float = 1e-8
) -> torch.Tensor:
    """Pure-torch reference of `contrastive_cosine`."""
    other = z_other.detach()
    cos = (z * other).sum(dim=1) / (z.norm(dim=1).clamp_min(eps) * other.norm(dim=1).clamp_min(eps))
    sign = torch.where(same_task.to(torch.bool).to(z.device), -1.0, 1.0).to(z.dtype)
    return (sign * cos).mean()


class _ContrastiveCosine(torch.autograd.Function):
    @staticmethod
    def forward(
        ctx: Any, z: torch.Tensor, z_other: torch.Tensor, same: np.ndarray, eps: float
    ) -> torch.Tensor:
        loss, grad = _rust.contrastive_cosine(
            z.numpy(force=True), z_other.numpy(force=True), same, eps
        )
        ctx.grad = torch.from_numpy(grad)
        return torch.from_numpy(loss)

    @staticmethod
    def backward(ctx: Any, grad_out: torch.Tensor) -> tuple[Any, ...]:
        return _scaled(ctx.grad, grad_out), None, None, None


def contrastive_cosine(
    z: torch.Tensor, z_other: torch.Tensor, same_task: Any, *, eps: float = 1e-8
) -> torch.Tensor:
    """Contrastive loss on cosine similarity over pairs `(z[i], z_other[i])`.

    Per pair −cos(z, z_other) where `same_task[i]` is true (pull together) and +cos where it
    is false (push apart), averaged over the batch. `z_other` is stop-gradient.

    Args:
        z: (B, D) embeddings that receive the gradient.
        z_other: (B, D) partner embeddings (no gradient).
        same_task: (B,) booleans.
        eps: lower clamp of each norm, as in `torch.nn.functional.cosine_similarity`.
    """
    _check_pair(z, z_other, "z", "z_other")
    if _rust_ok(z, z_other):
        if isinstance(same_task, torch.Tensor):
            same_task = same_task.numpy(force=True)
        same = np.ascontiguousarray(same_task, dtype=np.bool_)
        if same.shape != (z.shape[0],):
            raise ValueError(f"same_task must have shape ({z.shape[0]},), got {same.shape}")
        return _ContrastiveCosine.apply(z, z_other, same, float(eps))
    same_t = torch.as_tensor(same_task, dtype=torch.bool)
    if same_t.shape != (z.shape[0],):
        raise ValueError(f"same_task must have shape ({z.shape[0]},), got {tuple(same_t.shape)}")
    return contrastive_cosine_reference(z, z_other, same_t, eps)


# --- feature distance -----------------------------------------------------------------


def feature_distance_reference(f_a: torch.Tensor, f_b: torch.Tensor, p: float = 2) -> torch.Tensor:
    """Pure-torch reference of `feature_distance`."""
    return torch.linalg.vector_norm(f_a - f_b, ord=p, dim=1).mean()


class _FeatureDistance(torch.autograd.Function):
    @staticmethod
    def forward(ctx: Any, f_a: torch.Tensor, f_b: torch.Tensor, p: float) -> torch.Tensor:
        loss, grad = _rust.feature_distance(f_a.numpy(force=True), f_b.numpy(force=True), p)
        ctx.grad = torch.from_numpy(grad)
        return torch.from_numpy(loss)

    @staticmethod
    def backward(ctx: Any, grad_out: torch.Tensor) -> tuple[Any, ...]:
        g = _scaled(ctx.grad, grad_out)
        return (
            g if ctx.needs_input_grad[0] else None,
            -g if ctx.needs_input_grad[1] else None,
            None,
        )


def feature_distance(f_a: torch.Tensor, f_b: torch.Tensor, p: float = 2) -> torch.Tensor:
    """Batch mean of ‖f_a[i] − f_b[i]‖_p (p ≥ 1 or `float('inf')`); gradients flow into both."""
    _check_pair(f_a, f_b, "f_a", "f_b")
    if not (float(p) >= 1.0):
        raise ValueError(f"p must be >= 1 (or inf), got {p}")
    if _rust_ok(f_a, f_b):
        return _FeatureDistance.apply(f_a, f_b, float(p))
    return feature_distance_reference(f_a, f_b, p)


# --- BCE with logits ------------------------------------------------------------------


def bce_with_logits_reference(logits: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """Pure-torch reference of `bce_with_logits`."""
    return F.binary_cross_entropy_with_logits(logits, targets)


class _BCEWithLogits(torch.autograd.Function):
    @staticmethod
    def forward(ctx: Any, logits: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
        loss, grad = _rust.bce_with_logits(logits.numpy(force=True), targets.numpy(force=True))
        ctx.grad = torch.from_numpy(grad)
        if ctx.needs_input_grad[1]:
            # d loss / d targets = −logits / n: one torch op, only when it is needed
            ctx.logits = logits.detach()
        return torch.from_numpy(loss)

    @staticmethod
    def backward(ctx: Any, grad_out: torch.Tensor) -> tuple[Any, ...]:
        gx = _scaled(ctx.grad, grad_out) if ctx.needs_input_grad[0] else None
        gy = None
        if ctx.needs_input_grad[1]:
            gy = ctx.logits * (-grad_out / ctx.logits.numel())
        return gx, gy


def bce_with_logits(logits: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
    """Mean binary cross-entropy of `targets` under `sigmoid(logits)` (any equal shapes)."""
    if logits.shape != targets.shape:
        raise ValueError(
            "targets must have the shape of logits "
            f"{tuple(logits.shape)}, got {tuple(targets.shape)}"
        )
    if logits.numel() == 0:
        raise ValueError("logits must hold at least one value")
    if _rust_ok(logits, targets):
        return _BCEWithLogits.apply(logits, targets)
    return bce_with_logits_reference(logits, targets)
