"""write_result / read_result: contents, round trip, atomicity."""

from __future__ import annotations

import datetime as dt
import json
import os
from pathlib import Path

import numpy as np
import pytest

import dtail.eval.results as results
from dtail.eval import read_result, write_result


def write(path: Path, **overrides: object) -> Path:
    kwargs: dict[str, object] = {
        "experiment": "dtail_pendulum_cartpole",
        "config": {"agent": {"lr": 1e-4}, "path": Path("/tmp/x")},
        "seeds": 0,
        "metrics": {"DTAIL-GAN": {"deterioration_pp": np.float32(2.5), "n": np.int64(3)}},
        "wall_time_s": 12.5,
        "env_steps": 1000,
    }
    kwargs.update(overrides)
    return write_result(path, **kwargs)  # type: ignore[arg-type]


def test_round_trip_with_versions_and_machine(tmp_path: Path) -> None:
    path = write(tmp_path / "run" / "result.json", extra={"nan": float("nan")})
    data = read_result(path)
    assert data["format"] == results.RESULT_FORMAT
    assert data["experiment"] == "dtail_pendulum_cartpole"
    assert data["seed"] == 0 and data["seeds"] == [0]
    assert data["config"] == {"agent": {"lr": 1e-4}, "path": "/tmp/x"}
    assert data["metrics"] == {"DTAIL-GAN": {"deterioration_pp": 2.5, "n": 3}}
    assert data["wall_time_s"] == 12.5 and data["env_steps"] == 1000
    assert data["extra"] == {"nan": None}
    versions = data["versions"]
    for key in (
        "dtail",
        "torch",
        "numpy",
        "gymnasium",
        "stable_baselines3",
        "mujoco",
        "metaworld",
        "gymnasium_robotics",
    ):
        assert key in versions
    assert versions["numpy"] == np.__version__
    assert versions["dtail"] is not None
    machine = data["machine"]
    assert machine["cpu_count"] == os.cpu_count()
    assert isinstance(machine["torch_threads"], int)
    assert isinstance(machine["cuda_available"], bool)
    assert "platform" in machine and "processor" in machine
    assert dt.datetime.fromisoformat(data["timestamp"]).tzinfo is not None
    json.loads(path.read_text())  # strict JSON (no NaN)


def test_several_seeds(tmp_path: Path) -> None:
    data = read_result(write(tmp_path / "r.json", seeds=[0, 1, 2]))
    assert data["seeds"] == [0, 1, 2] and data["seed"] is None


def test_missing_distribution_is_null(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(results.VERSIONED_PACKAGES, "metaworld", ("no-such-dist-dtail",))
    assert results.library_versions()["metaworld"] is None


def test_failed_write_keeps_old_file_and_leaves_no_temp(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = write(tmp_path / "result.json")
    before = path.read_text()
    with pytest.raises(TypeError, match=r"metrics\.DTAIL-GAN\.bad"):
        write(path, metrics={"DTAIL-GAN": {"bad": object()}})
    assert path.read_text() == before

    def crash(src: str, dst: str) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(results.os, "replace", crash)
    with pytest.raises(OSError, match="disk full"):
        write(path, env_steps=2000)
    assert path.read_text() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.json"]


def test_bad_arguments_and_bad_files(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="seeds"):
        write(tmp_path / "a.json", seeds=[-1])
    with pytest.raises(ValueError, match="env_steps"):
        write(tmp_path / "a.json", env_steps=-5)
    bad = tmp_path / "bad.json"
    bad.write_text('{"experiment": ')
    with pytest.raises(ValueError, match=r"bad\.json"):
        read_result(bad)
    bad.write_text("[1, 2]")
    with pytest.raises(ValueError, match="JSON object"):
        read_result(bad)
    with pytest.raises(FileNotFoundError):
        read_result(tmp_path / "missing.json")
