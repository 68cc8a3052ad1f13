"""Plots of an adaptation run (PNG, matplotlib's Agg canvas; pyplot is not used).

- `plot_success_curves`: source and target success over env steps, with a vertical line
  where adaptation starts (the measured counterpart of the thesis's Fig. 5.3);
- `plot_embeddings_tsne`: a t-SNE map of source vs target task embeddings z = E(s)
  (the thesis's Fig. 5.7).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["HISTORY_KEYS", "plot_embeddings_tsne", "plot_success_curves", "validate_history"]

#: The keys of one history point (an evaluation during training).
HISTORY_KEYS: tuple[str, ...] = ("env_steps", "phase", "task", "role", "success")
_PHASES = ("source", "adapt")
_ROLES = ("source", "target")


def validate_history(history: Sequence[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    """Check a success history (list of evaluation points) and return it as a list.

    Each point: ``{"env_steps": int, "phase": "source" | "adapt", "task": str,
    "role": "source" | "target", "success": float in [0, 1], "return": float}``
    (``"return"`` optional).

    Raises:
        ValueError: an empty history, or a point with a missing or bad field (named).
    """
    points = list(history)
    if not points:
        raise ValueError("history is empty: expected a list of evaluation points")
    for i, point in enumerate(points):
        if not isinstance(point, Mapping):
            raise ValueError(f"history[{i}] must be a dict, got {type(point).__name__}")
        missing = [k for k in HISTORY_KEYS if k not in point]
        if missing:
            raise ValueError(f"history[{i}] is missing {missing}: {dict(point)!r}")
        if point["phase"] not in _PHASES:
            raise ValueError(f"history[{i}]['phase'] must be one of {_PHASES}: {point['phase']!r}")
        if point["role"] not in _ROLES:
            raise ValueError(f"history[{i}]['role'] must be one of {_ROLES}: {point['role']!r}")
        success = float(point["success"])
        if not 0.0 <= success <= 1.0:
            raise ValueError(f"history[{i}]['success'] must be in [0, 1], got {success}")
        if int(point["env_steps"]) < 0:
            raise ValueError(f"history[{i}]['env_steps'] must be >= 0: {point['env_steps']!r}")
    return points


def _canvas(width: float, height: float) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Any, path: str | os.PathLike[str]) -> Path:
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(target, format="png")
    return target


def plot_success_curves(
    history: Sequence[Mapping[str, Any]],
    path: str | os.PathLike[str],
    *,
    title: str | None = None,
) -> Path:
    """Success (%) of each task over env steps; a dashed line where adaptation starts.

    One line per task, labelled with its role (source / target). The adaptation start is the
    smallest ``env_steps`` of a point with ``phase == "adapt"``. Dotted lines mark 95 % and
    90 % (the stability criterion of `dtail.eval.collapse_check`).

    Args:
        history: evaluation points (see `validate_history`).
        path: the PNG file to write (parent folders are created).
        title: the figure title.

    Returns:
        The path written.
    """
    points = validate_history(history)
    fig = _canvas(7.0, 4.0)
    ax = fig.add_subplot()
    tasks: dict[str, str] = {}
    for point in points:
        tasks.setdefault(str(point["task"]), str(point["role"]))
    for task, role in tasks.items():
        mine = sorted(
            (p for p in points if str(p["task"]) == task), key=lambda p: int(p["env_steps"])
        )
        steps = [int(p["env_steps"]) for p in mine]
        success = [100.0 * float(p["success"]) for p in mine]
        ax.plot(steps, success, marker="o", markersize=3, label=f"{task} ({role})")
    adapt_steps = [int(p["env_steps"]) for p in points if p["phase"] == "adapt"]
    if adapt_steps:
        ax.axvline(min(adapt_steps), color="k", linestyle="--", linewidth=1, label="adaptation")
    for level in (95, 90):
        ax.axhline(level, color="grey", linestyle=":", linewidth=0.8)
    ax.set_xlabel("env steps")
    ax.set_ylabel("success (%)")
    ax.set_ylim(-3, 103)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize="small")
    if title:
        ax.set_title(title)
    return _save(fig, path)


def _embedding_array(z: Any, name: str) -> np.ndarray:
    arr = np.asarray(z, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[0] < 1:
        raise ValueError(f"{name} must be a 2-D (n, d) array with n >= 1, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} contains NaN or inf")
    return arr


def plot_embeddings_tsne(
    z_source: Any,
    z_target: Any,
    path: str | os.PathLike[str],
    *,
    seed: int = 0,
    labels: tuple[str, str] = ("source", "target"),
    max_points: int = 1000,
    title: str | None = None,
) -> Path:
    """A 2-D t-SNE map (scikit-learn) of source vs target embeddings.

    Each set is subsampled without replacement to at most ``max_points`` rows with
    ``numpy.random.default_rng(seed)``; t-SNE uses ``random_state=seed`` and PCA
    initialisation and runs on one OpenMP thread, so the plot is deterministic for a seed.

    Args:
        z_source: (n, d) source-task embeddings (d = 64 for DTAIL-GAN).
        z_target: (m, d) target-task embeddings.
        path: the PNG file to write.
        seed: seeds the subsampling and t-SNE.
        labels: legend labels of the two sets.
        max_points: the subsampling limit per set.
        title: the figure title.

    Returns:
        The path written.

    Raises:
        ValueError: not 2-D, different widths, NaN/inf, fewer than 4 points in total.
    """
    from sklearn.manifold import TSNE
    from threadpoolctl import threadpool_limits

    zs = _embedding_array(z_source, "z_source")
    zt = _embedding_array(z_target, "z_target")
    if zs.shape[1] != zt.shape[1]:
        raise ValueError(
            f"z_source and z_target must have the same width, got {zs.shape} and {zt.shape}"
        )
    rng = np.random.default_rng(seed)
    if len(zs) > max_points:
        zs = zs[np.sort(rng.choice(len(zs), size=max_points, replace=False))]
    if len(zt) > max_points:
        zt = zt[np.sort(rng.choice(len(zt), size=max_points, replace=False))]
    data = np.concatenate([zs, zt])
    if len(data) < 4:
        raise ValueError(f"t-SNE needs at least 4 points in total, got {len(data)}")
    perplexity = float(min(30.0, (len(data) - 1) / 3))
    # One OpenMP thread: bit-reproducible, and many times faster than an oversubscribed pool
    # on a busy machine (measured: 100 points, 12 s with the default pool, 0.6 s with one).
    with threadpool_limits(limits=1):
        coords = TSNE(
            n_components=2, perplexity=perplexity, init="pca", random_state=seed, n_jobs=1
        ).fit_transform(data)
    fig = _canvas(5.5, 5.0)
    ax = fig.add_subplot()
    ax.scatter(*coords[: len(zs)].T, s=6, alpha=0.6, label=f"{labels[0]} (n={len(zs)})")
    ax.scatter(*coords[len(zs) :].T, s=6, alpha=0.6, label=f"{labels[1]} (n={len(zt)})")
    ax.set_xticks([])
    ax.set_yticks([])
    ax.legend(loc="best", fontsize="small")
    ax.set_title(title or "t-SNE of task embeddings")
    return _save(fig, path)
