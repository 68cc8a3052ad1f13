"""Rust-backed losses: values and gradients equal the torch references within 1e-5; the
reference path runs for float64 / non-contiguous inputs."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from hypothesis import given, settings
from hypothesis import strategies as st

from dtail import losses

TOL = dict(atol=1e-5, rtol=1e-5)


def _pair(seed: int, b: int, d: int, scale: float = 1.0):
    g = torch.Generator().manual_seed(seed)
    return (
        torch.randn(b, d, generator=g) * scale,
        torch.randn(b, d, generator=g) * scale,
        torch.rand(b, generator=g) < 0.5,
    )


@settings(max_examples=40, deadline=None)
@given(
    b=st.integers(1, 64),
    d=st.integers(1, 80),
    seed=st.integers(0, 10_000),
    scale=st.sampled_from([0.1, 1.0, 50.0]),
)
def test_contrastive_matches_reference_and_torch(b: int, d: int, seed: int, scale: float) -> None:
    z, zo, same = _pair(seed, b, d, scale)
    z1 = z.clone().requires_grad_(True)
    z2 = z.clone().requires_grad_(True)
    z3 = z.clone().requires_grad_(True)
    ours = losses.contrastive_cosine(z1, zo, same)
    ref = losses.contrastive_cosine_reference(z2, zo, same)
    sign = torch.where(same, -1.0, 1.0)
    builtin = (sign * F.cosine_similarity(z3, zo, dim=1)).mean()
    assert ours.grad_fn is not None and "ContrastiveCosine" in type(ours.grad_fn).__name__
    torch.testing.assert_close(ours, ref, **TOL)
    torch.testing.assert_close(ours, builtin, **TOL)
    (ours * 2.5).backward()
    (ref * 2.5).backward()
    (builtin * 2.5).backward()
    # float32 rounding of the gradient's two terms, each of size ~ 1 / (b |z_i|), which
    # cancel exactly for d = 1: a row with a tiny norm needs a proportionally larger atol
    cond = float((2.5 / (b * z.norm(dim=1).clamp_min(1e-8))).max())
    tol = dict(atol=max(1e-5, 2e-6 * cond), rtol=1e-5)
    torch.testing.assert_close(z1.grad, z2.grad, **tol)
    torch.testing.assert_close(z1.grad, z3.grad, **tol)


def test_contrastive_no_gradient_into_other_and_semantics() -> None:
    z = torch.tensor([[1.0, 0.0], [1.0, 0.0]], requires_grad=True)
    zo = torch.tensor([[1.0, 0.0], [1.0, 0.0]], requires_grad=True)
    loss = losses.contrastive_cosine(z, zo, [True, False])
    assert loss.item() == pytest.approx(0.0)  # −1 (pulled) + 1 (pushed)
    loss.backward()
    assert zo.grad is None
    assert losses.contrastive_cosine(z, zo, [True, True]).item() == pytest.approx(-1.0)


def test_contrastive_zero_vector_is_finite() -> None:
    z = torch.zeros(3, 4, requires_grad=True)
    zo = torch.randn(3, 4)
    loss = losses.contrastive_cosine(z, zo, torch.tensor([True, False, True]))
    loss.backward()
    ref_z = torch.zeros(3, 4, requires_grad=True)
    losses.contrastive_cosine_reference(ref_z, zo, torch.tensor([True, False, True])).backward()
    assert torch.isfinite(z.grad).all()
    torch.testing.assert_close(z.grad, ref_z.grad, **TOL)


def test_reference_path_for_float64_and_noncontiguous() -> None:
    z, zo, same = _pair(0, 8, 5)
    z64 = z.double().requires_grad_(True)
    out = losses.contrastive_cosine(z64, zo.double(), same)
    assert "ContrastiveCosine" not in type(out.grad_fn).__name__
    assert torch.autograd.gradcheck(
        lambda a: losses.contrastive_cosine(a, zo.double(), same), (z64,)
    )
    zt = torch.randn(5, 8).t().requires_grad_(True)  # non-contiguous view
    out = losses.contrastive_cosine(zt, zo, same)
    torch.testing.assert_close(out, losses.contrastive_cosine_reference(zt, zo, same), **TOL)


@settings(max_examples=40, deadline=None)
@given(
    b=st.integers(1, 64),
    d=st.integers(1, 40),
    seed=st.integers(0, 10_000),
    p=st.sampled_from([1.0, 1.5, 2.0, 3.0, float("inf")]),
)
def test_feature_distance_matches_reference(b: int, d: int, seed: int, p: float) -> None:
    fa, fb, _ = _pair(seed, b, d)
    a1, b1 = fa.clone().requires_grad_(True), fb.clone().requires_grad_(True)
    a2, b2 = fa.clone().requires_grad_(True), fb.clone().requires_grad_(True)
    ours = losses.feature_distance(a1, b1, p=p)
    ref = losses.feature_distance_reference(a2, b2, p=p)
    torch.testing.assert_close(ours, ref, **TOL)
    ours.backward()
    ref.backward()
    torch.testing.assert_close(a1.grad, a2.grad, **TOL)
    torch.testing.assert_close(b1.grad, b2.grad, **TOL)


def test_feature_distance_numeric_gradient_and_zero_difference() -> None:
    fa = torch.randn(4, 3, dtype=torch.float64, requires_grad=True)
    fb = torch.randn(4, 3, dtype=torch.float64)
    assert torch.autograd.gradcheck(lambda a: losses.feature_distance(a, fb), (fa,))
    same = torch.ones(2, 3, requires_grad=True)
    loss = losses.feature_distance(same, torch.ones(2, 3))
    loss.backward()
    assert loss.item() == 0.0 and torch.all(same.grad == 0)
    with pytest.raises(ValueError, match="p must be"):
        losses.feature_distance(fa.float(), fb.float(), p=0.5)


@settings(max_examples=40, deadline=None)
@given(n=st.integers(1, 600), seed=st.integers(0, 10_000), scale=st.sampled_from([0.1, 3.0, 30.0]))
def test_bce_matches_torch(n: int, seed: int, scale: float) -> None:
    g = torch.Generator().manual_seed(seed)
    x = torch.randn(n, generator=g) * scale
    y = torch.rand(n, generator=g)
    x1, y1 = x.clone().requires_grad_(True), y.clone().requires_grad_(True)
    x2, y2 = x.clone().requires_grad_(True), y.clone().requires_grad_(True)
    ours = losses.bce_with_logits(x1, y1)
    ref = F.binary_cross_entropy_with_logits(x2, y2)
    assert "BCEWithLogits" in type(ours.grad_fn).__name__
    torch.testing.assert_close(ours, ref, **TOL)
    (ours * 0.3).backward()
    (ref * 0.3).backward()
    torch.testing.assert_close(x1.grad, x2.grad, **TOL)
    torch.testing.assert_close(y1.grad, y2.grad, **TOL)


def test_bce_extreme_logits_and_2d() -> None:
    x = torch.tensor([[1e4, -1e4], [0.0, 20.0]], requires_grad=True)
    y = torch.tensor([[1.0, 0.0], [1.0, 0.0]])
    loss = losses.bce_with_logits(x, y)
    loss.backward()
    torch.testing.assert_close(loss, F.binary_cross_entropy_with_logits(x.detach(), y), **TOL)
    assert torch.isfinite(x.grad).all()


def test_bad_shapes() -> None:
    with pytest.raises(ValueError, match="targets"):
        losses.bce_with_logits(torch.zeros(3), torch.zeros(4))
    with pytest.raises(ValueError, match="z_other"):
        losses.contrastive_cosine(torch.zeros(3, 2), torch.zeros(3, 4), [True] * 3)
    with pytest.raises(ValueError, match="same_task"):
        losses.contrastive_cosine(torch.zeros(3, 2), torch.zeros(3, 2), [True] * 2)
    with pytest.raises(ValueError, match="at least one"):
        losses.feature_distance(torch.zeros(0, 2), torch.zeros(0, 2))


def test_rust_boundary_errors() -> None:
    from dtail import _rust

    with pytest.raises(TypeError, match="z"):
        _rust.contrastive_cosine(np.zeros((2, 2)), np.zeros((2, 2), np.float32), np.zeros(2, bool))
    with pytest.raises(ValueError, match="z_other"):
        _rust.contrastive_cosine(
            np.zeros((2, 2), np.float32), np.zeros((3, 2), np.float32), np.zeros(2, bool)
        )
    with pytest.raises(ValueError, match="C-contiguous"):
        _rust.bce_with_logits(np.zeros(8, np.float32)[::2], np.zeros(4, np.float32))


def test_upstream_gradient_scales_and_double_backward_is_refused() -> None:
    z, zo, same = _pair(1, 8, 5)
    z1 = z.clone().requires_grad_(True)
    z2 = z.clone().requires_grad_(True)
    (3.0 * losses.contrastive_cosine(z1, zo, same)).backward()
    (3.0 * losses.contrastive_cosine_reference(z2, zo, same)).backward()
    torch.testing.assert_close(z1.grad, z2.grad, **TOL)
    x = torch.randn(6, requires_grad=True)
    loss = losses.bce_with_logits(x, torch.rand(6))
    with pytest.raises(RuntimeError, match="double backward"):
        torch.autograd.grad(loss, x, create_graph=True)
