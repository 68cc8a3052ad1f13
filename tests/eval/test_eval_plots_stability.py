"""Plots write PNGs; collapse_check on synthetic histories."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dtail.eval import collapse_check, plot_embeddings_tsne, plot_success_curves

PNG = b"\x89PNG\r\n\x1a\n"


def history(source: list[float], target: list[float], *, step: int = 1000) -> list[dict]:
    """Source trained alone for len(source) - len(target) points, then both during adapt."""
    points = []
    n_source_only = len(source) - len(target)
    for i, s in enumerate(source):
        phase = "source" if i < n_source_only else "adapt"
        points.append(
            {
                "env_steps": i * step,
                "phase": phase,
                "task": "pendulum",
                "role": "source",
                "success": s,
                "return": -200.0,
            }
        )
    for j, t in enumerate(target):
        i = n_source_only + j
        points.append(
            {
                "env_steps": i * step,
                "phase": "adapt",
                "task": "cartpole-continuous",
                "role": "target",
                "success": t,
                "return": 400.0,
            }
        )
    return points


def test_success_curves_png(tmp_path: Path) -> None:
    path = plot_success_curves(
        history([0.0, 0.5, 1.0, 1.0, 0.9], [0.0, 0.6, 1.0]),
        tmp_path / "out" / "curves.png",
        title="Pendulum → CartPole",
    )
    data = path.read_bytes()
    assert data.startswith(PNG) and len(data) > 5000


def test_success_curves_bad_history(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="empty"):
        plot_success_curves([], tmp_path / "x.png")
    with pytest.raises(ValueError, match=r"history\[0\] is missing \['role'\]"):
        plot_success_curves(
            [{"env_steps": 0, "phase": "source", "task": "a", "success": 1.0}], tmp_path / "x.png"
        )
    with pytest.raises(ValueError, match="success"):
        plot_success_curves(
            [{"env_steps": 0, "phase": "source", "task": "a", "role": "source", "success": 97}],
            tmp_path / "x.png",
        )


def test_tsne_png_is_deterministic(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    zs = rng.normal(0.0, 1.0, size=(60, 64))
    zt = rng.normal(3.0, 1.0, size=(1200, 64))  # subsampled
    a = plot_embeddings_tsne(zs, zt, tmp_path / "a.png", seed=1, max_points=50)
    b = plot_embeddings_tsne(zs, zt, tmp_path / "b.png", seed=1, max_points=50)
    assert a.read_bytes().startswith(PNG) and a.stat().st_size > 5000
    assert a.read_bytes() == b.read_bytes()
    with pytest.raises(ValueError, match="same width"):
        plot_embeddings_tsne(zs, zt[:, :3], tmp_path / "c.png")
    with pytest.raises(ValueError, match="2-D"):
        plot_embeddings_tsne(zs[0], zt, tmp_path / "c.png")


def test_collapse_check_stable() -> None:
    report = collapse_check(history([0.2, 0.96, 0.93, 1.0, 0.91], [0.1, 0.95, 1.0]))
    source = report["pendulum"]
    assert source["reached"] and source["reached_at"] == 1000
    assert source["stable"] and source["violations"] == []
    assert source["role"] == "source" and source["n_evaluations"] == 5
    assert report["cartpole-continuous"]["reached_at"] == 3000
    assert report["cartpole-continuous"]["stable"]


def test_collapse_check_collapse() -> None:
    # like GAIL on Pendulum: 100 % then down to 0 %
    report = collapse_check(history([0.5, 1.0, 1.0, 0.0, 0.95, 0.85], [0.0, 0.0, 0.2]))
    source = report["pendulum"]
    assert source["reached_at"] == 1000 and not source["stable"]
    assert source["violations"] == [
        {"env_steps": 3000, "phase": "adapt", "success": 0.0},
        {"env_steps": 5000, "phase": "adapt", "success": 0.85},
    ]
    target = report["cartpole-continuous"]
    assert not target["reached"] and target["reached_at"] is None and target["stable"]
    assert target["max_success"] == 0.2 and target["final_success"] == 0.2


def test_collapse_check_orders_by_steps_and_validates() -> None:
    points = history([1.0, 0.5], [])
    points.reverse()  # out of order: the 0.5 point comes first by position
    assert collapse_check(points)["pendulum"]["stable"] is False
    with pytest.raises(ValueError, match="floor"):
        collapse_check(points, reach=0.9, floor=0.95)
