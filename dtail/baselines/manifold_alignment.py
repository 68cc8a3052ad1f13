"""Manifold alignment without correspondence (Wang & Mahadevan, IJCAI 2009), the inter-state
mapping that Target-Apprentice transfer learns in the paper (after Bou Ammar et al., AAAI
2015, "Unsupervised Cross-Domain Transfer in Policy Gradient RL via Manifold Alignment").

Given unpaired states X (n × p) of one task and Y (m × q) of another:

1. Each point's local geometry: the distance matrix R of the point and its k nearest
   neighbours in its own task, `(k + 1) × (k + 1)`, the point first.
2. Cross-task similarity from local geometry alone: ``W_ij = exp(−d(R_xi, R_yj) / δ)`` with
   d the smallest, over the k! orders of the neighbours, of
   ``min(‖R_y − s₁·R_x‖_F, ‖R_x − s₂·R_y‖_F)`` (s₁, s₂ the least-squares scales), δ the
   median distance.
3. Linear projections α (p × d), β (q × d) into a shared d-dimensional space that keep each
   task's k-nearest-neighbour graph (heat kernel) and put similar points together: the d
   smallest generalized eigenvectors of ``Z L Zᵀ γ = λ Z D Zᵀ γ`` with
   ``L = [[L_x + μ·Ω_r, −μ·W], [−μ·Wᵀ, L_y + μ·Ω_c]]`` (Ω_r, Ω_c the row and column sums of
   W), D the graphs' degrees and Z the block-diagonal of Xᵀ and Yᵀ.
4. The inter-state maps through the shared space: ``x ≈ (αᵀ)⁺ βᵀ y`` and ``y ≈ (βᵀ)⁺ αᵀ x``.

Everything is NumPy; the inputs should be standardized (the caller's job).
"""

from __future__ import annotations

import itertools

import numpy as np

__all__ = ["alignment_maps", "local_geometry_similarity", "manifold_alignment"]


def _knn(x: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices (n, k) of each row's k nearest other rows, and all squared distances."""
    d2 = ((x[:, None, :] - x[None, :, :]) ** 2).sum(-1)
    np.fill_diagonal(d2, np.inf)
    idx = np.argsort(d2, axis=1, kind="stable")[:, :k]
    np.fill_diagonal(d2, 0.0)
    return idx, d2


def _patches(x: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Local distance matrices (n, k + 1, k + 1) of each point and its neighbours."""
    pts = np.concatenate([x[:, None, :], x[idx]], axis=1)  # (n, k + 1, dim)
    return np.sqrt(((pts[:, :, None, :] - pts[:, None, :, :]) ** 2).sum(-1))


def local_geometry_similarity(
    x: np.ndarray, y: np.ndarray, *, k: int = 4, matches: int = 3, chunk: int = 64
) -> np.ndarray:
    """Step 2 of the module docstring: W (n, m) between the rows of `x` and `y`, from their
    k-neighbourhoods' shapes only (so x and y may have different widths), each row and
    column keeping its `matches` closest shapes (0 elsewhere)."""
    return _similarity(x, _knn(x, k)[0], y, _knn(y, k)[0], matches=matches, chunk=chunk)


def _similarity(
    x: np.ndarray, idx_x: np.ndarray, y: np.ndarray, idx_y: np.ndarray, *, matches: int, chunk: int
) -> np.ndarray:
    """`local_geometry_similarity` given each task's k-nearest-neighbour indices."""
    k = idx_x.shape[1]
    rx, ry = _patches(x, idx_x), _patches(y, idx_y)
    perms = [(0, *(1 + np.array(p))) for p in itertools.permutations(range(k))]
    ry_p = np.stack([ry[:, p][:, :, p] for p in perms], axis=1)  # (m, k!, k+1, k+1)
    a = rx.reshape(len(rx), -1)  # (n, e)
    b = ry_p.reshape(len(ry), len(perms), -1)  # (m, P, e)
    aa = (a * a).sum(1)  # (n,)
    bb = (b * b).sum(2)  # (m, P)
    dist = np.empty((len(a), len(b)))
    for lo in range(0, len(a), chunk):
        ab = np.einsum("ie,mpe->imp", a[lo : lo + chunk], b)  # (c, m, P)
        ai = aa[lo : lo + chunk, None, None]
        # ‖b − s₁a‖² = bb − ab²/aa and ‖a − s₂b‖² = aa − ab²/bb at the best scales
        d1 = np.maximum(bb[None] - ab**2 / np.maximum(ai, 1e-12), 0.0)
        d2 = np.maximum(ai - ab**2 / np.maximum(bb[None], 1e-12), 0.0)
        dist[lo : lo + chunk] = np.sqrt(np.minimum(d1, d2)).min(axis=2)
    # only each point's `matches` most similar points of the other task (either way) are
    # linked: a dense W asks every pair to meet and collapses the projections
    keep = np.zeros(dist.shape, bool)
    rows = np.arange(len(dist))[:, None]
    keep[rows, np.argsort(dist, axis=1, kind="stable")[:, :matches]] = True
    cols = np.arange(dist.shape[1])[None, :]
    keep[np.argsort(dist, axis=0, kind="stable")[:matches], cols] = True
    delta = max(float(np.median(dist[keep])), 1e-12)
    return np.where(keep, np.exp(-dist / delta), 0.0)


def _graph(idx: np.ndarray, d2: np.ndarray) -> np.ndarray:
    """Symmetric k-nearest-neighbour heat-kernel weights (n, n), from `_knn`'s output."""
    n, k = idx.shape
    rows = np.repeat(np.arange(n), k)
    cols = idx.reshape(-1)
    sigma2 = max(float(np.median(d2[rows, cols])), 1e-12)
    w = np.zeros_like(d2)
    w[rows, cols] = np.exp(-d2[rows, cols] / sigma2)
    return np.maximum(w, w.T)


def manifold_alignment(
    x: np.ndarray,
    y: np.ndarray,
    *,
    dim: int | None = None,
    k: int = 4,
    mu: float = 1.0,
    ridge: float = 1e-6,
) -> tuple[np.ndarray, np.ndarray]:
    """Projections α (p, d) and β (q, d) of centred rows of `x` (n, p) and `y` (m, q) into a
    shared space (module docstring, steps 1–3), found in each task's whitened principal
    coordinates (directions a task never varies along dropped); `dim` d defaults to the
    smaller of the two ranks. `ridge` (relative to the mean diagonal) keeps the constraint
    matrix positive definite."""
    x, y = np.asarray(x, np.float64), np.asarray(y, np.float64)
    if x.ndim != 2 or y.ndim != 2 or len(x) <= k or len(y) <= k:
        raise ValueError(
            f"manifold alignment needs two 2-D arrays of more than k = {k} rows, got "
            f"{x.shape} and {y.shape}"
        )
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("manifold alignment needs finite states")
    knn_x, knn_y = _knn(x, k), _knn(y, k)
    w = mu * _similarity(x, knn_x[0], y, knn_y[0], matches=3, chunk=64)
    wx, wy = _graph(*knn_x), _graph(*knn_y)
    deg_x, deg_y = wx.sum(1), wy.sum(1)
    # the projections are sought in each task's whitened principal coordinates (the same
    # costs): a direction a task's states never vary along would otherwise give a zero-cost
    # projection and a degenerate map
    wx_map, wy_map = _whitening(x), _whitening(y)
    x, y = (x - x.mean(0)) @ wx_map, (y - y.mean(0)) @ wy_map
    p, q = x.shape[1], y.shape[1]
    d = min(p, q) if dim is None else dim
    if not 1 <= d <= p + q:
        raise ValueError(f"dim must lie in [1, {p + q}] (the states' ranks), got {dim}")
    lap = np.block(
        [
            [np.diag(deg_x + w.sum(1)) - wx, -w],
            [-w.T, np.diag(deg_y + w.sum(0)) - wy],
        ]
    )
    deg = np.concatenate([deg_x, deg_y])
    z = np.zeros((p + q, len(x) + len(y)))
    z[:p, : len(x)], z[p:, len(x) :] = x.T, y.T
    a = z @ lap @ z.T
    b = (z * deg) @ z.T
    b += ridge * np.trace(b) / len(b) * np.eye(len(b))
    chol = np.linalg.cholesky(b)
    inv = np.linalg.inv(chol)
    vals, vecs = np.linalg.eigh(inv @ a @ inv.T)
    gamma = inv.T @ vecs[:, np.argsort(vals)[:d]]
    return wx_map @ gamma[:p], wy_map @ gamma[p:]


def _whitening(x: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """(width, rank) map of centred rows to unit-variance principal coordinates, the
    directions of (relative) variance below `tol`² dropped."""
    _, sv, vt = np.linalg.svd(x - x.mean(0), full_matrices=False)
    keep = sv > tol * max(float(sv[0]), 1e-300)
    if not keep.any():
        raise ValueError("manifold alignment needs states that vary")
    return vt[keep].T * (np.sqrt(len(x)) / sv[keep])


def alignment_maps(alpha: np.ndarray, beta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Step 4: the matrices (p, q) and (q, p) that take a y row to x units (``x ≈ M_xy y``)
    and an x row to y units, through the shared space of `manifold_alignment`."""
    return np.linalg.pinv(alpha.T) @ beta.T, np.linalg.pinv(beta.T) @ alpha.T
