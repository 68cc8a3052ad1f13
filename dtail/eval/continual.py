"""Continual-learning metrics over an accuracy matrix (pure NumPy), its heatmap and JSON.

R is N×N: ``R[i][j]`` is the success on task j after learning tasks 0..i (NaN where it was
not measured, e.g. tasks j > i + 1, which no metric here reads). With ``b[j]`` the success
of the initial (untrained) policy on task j:

- average final success: mean of the last row, (1/N) Σ_j R[N−1][j];
- BWT (GEM, Lopez-Paz & Ranzato 2017; LIBERO reports the same difference with the opposite
  sign as "NBT" for the last row): (1/(N−1)) Σ_{j<N−1} R[N−1][j] − R[j][j]; ≤ 0 means
  forgetting;
- FWT (GEM): (1/(N−1)) Σ_{j≥1} R[j−1][j] − b[j], the success on task j before it is learned
  (zero-shot, with the policy of the task learned last) over the initial policy's;
- FWT (LIBERO, Liu et al. 2023): (1/N) Σ_k FWT_k, FWT_k the mean success on task k over the
  checkpoints taken while task k is learned (LIBERO: every 5 epochs); with only the end of
  each phase, FWT_k = R[k][k];
- NBT (LIBERO): (1/(N−1)) Σ_{k<N−1} NBT_k, NBT_k = (1/(N−1−k)) Σ_{τ>k} R[k][k] − R[τ][k]
  (the mean drop of task k over every later stage; ≥ 0 means forgetting).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "accuracy_matrix",
    "average_final_success",
    "bwt",
    "continual_metrics",
    "fwt_gem",
    "fwt_libero",
    "nbt_libero",
    "plot_accuracy_matrices",
]


def accuracy_matrix(rows: Sequence[Sequence[float | None]], n: int | None = None) -> np.ndarray:
    """An N×N float matrix from rows of successes (None / missing entries → NaN); `n`: N
    (default: the number of rows). Raises `ValueError` for a row longer than N or a value
    outside [0, 1]."""
    n = len(rows) if n is None else n
    r = np.full((n, n), np.nan)
    if len(rows) > n:
        raise ValueError(f"{len(rows)} rows for {n} tasks")
    for i, row in enumerate(rows):
        if len(row) > n:
            raise ValueError(f"row {i} has {len(row)} entries for {n} tasks")
        for j, v in enumerate(row):
            if v is not None:
                r[i, j] = float(v)
    finite = r[np.isfinite(r)]
    if finite.size and (finite.min() < 0 or finite.max() > 1):
        raise ValueError("successes must lie in [0, 1]")
    return r


def _square(r: np.ndarray) -> np.ndarray:
    r = np.asarray(r, np.float64)
    if r.ndim != 2 or r.shape[0] != r.shape[1] or r.shape[0] < 1:
        raise ValueError(f"the accuracy matrix must be N×N, got shape {r.shape}")
    return r


def _need(values: np.ndarray, what: str) -> None:
    if not np.all(np.isfinite(values)):
        raise ValueError(f"{what} needs entries that were not measured (NaN)")


def average_final_success(r: np.ndarray) -> float:
    """Mean of the last row."""
    r = _square(r)
    _need(r[-1], "average final success")
    return float(np.mean(r[-1]))


def bwt(r: np.ndarray) -> float:
    """GEM's backward transfer: mean over j < N−1 of R[N−1][j] − R[j][j] (NaN for N = 1)."""
    r = _square(r)
    n = len(r)
    if n < 2:
        return float("nan")
    d = r[-1, : n - 1] - np.diag(r)[: n - 1]
    _need(d, "BWT")
    return float(np.mean(d))


def fwt_gem(r: np.ndarray, b: Sequence[float] | np.ndarray) -> float:
    """GEM's forward transfer: mean over j ≥ 1 of R[j−1][j] − b[j] (NaN for N = 1)."""
    r = _square(r)
    n = len(r)
    b = np.asarray(b, np.float64).reshape(-1)
    if len(b) != n:
        raise ValueError(f"b has {len(b)} entries for {n} tasks")
    if n < 2:
        return float("nan")
    d = np.array([r[j - 1, j] - b[j] for j in range(1, n)])
    _need(d, "GEM's FWT")
    return float(np.mean(d))


def fwt_libero(r: np.ndarray, curves: Sequence[Sequence[float]] | None = None) -> float:
    """LIBERO's forward transfer: mean over tasks k of the mean success on task k over the
    checkpoints of its learning phase (`curves[k]`; an empty or missing curve: R[k][k])."""
    r = _square(r)
    n = len(r)
    vals = []
    for k in range(n):
        c = list(curves[k]) if curves is not None and k < len(curves) else []
        vals.append(float(np.mean(c)) if c else float(r[k, k]))
    v = np.array(vals)
    _need(v, "LIBERO's FWT")
    return float(np.mean(v))


def nbt_libero(r: np.ndarray) -> float:
    """LIBERO's negative backward transfer: mean over k < N−1 of the mean over τ > k of
    R[k][k] − R[τ][k] (NaN for N = 1)."""
    r = _square(r)
    n = len(r)
    if n < 2:
        return float("nan")
    per = []
    for k in range(n - 1):
        d = r[k, k] - r[k + 1 :, k]
        _need(d, "LIBERO's NBT")
        per.append(float(np.mean(d)))
    return float(np.mean(per))


def continual_metrics(
    r: np.ndarray,
    b: Sequence[float] | np.ndarray | None = None,
    curves: Sequence[Sequence[float]] | None = None,
) -> dict[str, Any]:
    """Every metric of the module docstring as a JSON-able dict, with R; a metric that
    needs a cell that was not measured (NaN) is None."""

    def clean(x: float) -> float | None:
        return None if not np.isfinite(x) else float(x)

    def safe(fn: Any, *args: Any) -> float | None:
        try:
            return clean(fn(*args))
        except ValueError:  # it needs a cell that was not measured
            return None

    r = _square(r)
    out: dict[str, Any] = {
        "accuracy_matrix": [[clean(v) for v in row] for row in r],
        "average_final_success": safe(average_final_success, r),
        "bwt": safe(bwt, r),
        "nbt_libero": safe(nbt_libero, r),
        "fwt_libero": safe(fwt_libero, r, curves),
    }
    if b is not None:
        out["initial_success"] = [clean(float(v)) for v in b]
        out["fwt_gem"] = safe(fwt_gem, r, b)
    return out


def plot_accuracy_matrices(
    matrices: Mapping[str, np.ndarray],
    tasks: Sequence[str],
    path: str | os.PathLike[str],
    *,
    title: str = "",
) -> Path:
    """One heatmap per method of R (rows: after learning task i; columns: task j; %),
    side by side, saved as PNG; unmeasured cells are blank."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not matrices:
        raise ValueError("no accuracy matrix to plot")
    n = len(tasks)
    fig, axes = plt.subplots(
        1, len(matrices), figsize=(3.2 * len(matrices) + 1, 3.4), squeeze=False
    )
    im = None
    for col, (ax, (name, r)) in enumerate(zip(axes[0], matrices.items(), strict=True)):
        r = _square(np.asarray(r, np.float64))
        if len(r) != n:
            raise ValueError(f"{name}: a {len(r)}×{len(r)} matrix for {n} tasks")
        im = ax.imshow(100 * r, vmin=0, vmax=100, cmap="viridis")
        for i in range(n):
            for j in range(n):
                if np.isfinite(r[i, j]):
                    v = 100 * r[i, j]
                    ax.text(
                        j, i, f"{v:.0f}", ha="center", va="center", fontsize=7,
                        color="black" if v > 60 else "white",
                    )  # fmt: skip
        ax.set_xticks(range(n), [t[:12] for t in tasks], rotation=60, ha="right", fontsize=7)
        ax.set_yticks(range(n), [f"after {t[:12]}" if col == 0 else "" for t in tasks], fontsize=7)
        ax.set_title(name, fontsize=9)
    if im is not None:
        fig.colorbar(im, ax=axes[0].tolist(), shrink=0.8, label="success (%)")
    if title:
        fig.suptitle(title, fontsize=9)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path
