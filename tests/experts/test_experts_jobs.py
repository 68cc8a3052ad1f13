"""The collect job on a composed Hydra config."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

import dtail.cli
from dtail.data import load_demos
from dtail.experts.jobs import run_collect


def _cfg(tmp_path: Path, *overrides: str):
    with initialize_config_dir(config_dir=str(dtail.cli.config_dir()), version_base="1.3"):
        return compose(
            "config", overrides=["experiment=collect", f"output_dir={tmp_path}", *overrides]
        )


def test_run_collect_trains_saves_and_reuses(tmp_path, capsys) -> None:
    cfg = _cfg(
        tmp_path,
        "env=cartpole",
        "expert=ppo",
        "n_demos=2",
        "only_successful=false",
        "expert.total_timesteps=256",
        "+expert.hyperparams.n_steps=16",
    )
    result = run_collect(cfg)
    assert result["expert_source"] == "trained" and (tmp_path / "expert.zip").is_file()
    assert result["episodes"] == 2 and result["attempts"] == 2 and result["expert"] == "ppo"
    assert result["collect_seed"] == 10_000 and 0.0 <= result["success_rate"] <= 1.0
    demos = load_demos(result["demos_path"])
    assert Path(result["demos_path"]) == tmp_path / "demos.npz"
    assert len(demos) == 2 and demos.seed == 10_000
    assert result["return_mean"] == pytest.approx(float(demos.returns.mean()))
    out = capsys.readouterr().out
    assert "success rate" in out and "episodes" in out and "return" in out
    saved = json.loads((tmp_path / "result.json").read_text())
    assert saved["episodes"] == 2 and saved["return_mean"] == result["return_mean"]
    again = run_collect(cfg)  # the cached expert is loaded, not retrained
    assert again["expert_source"] == "loaded"
    assert again["return_mean"] == result["return_mean"]


def test_run_collect_scripted_to_demos_path(tmp_path) -> None:
    target = tmp_path / "sub" / "wo.npz"
    cfg = _cfg(tmp_path, "env=window-open", "expert=scripted", "n_demos=1", f"demos_path={target}")
    result = run_collect(cfg)
    assert result["expert"] == "scripted" and result["success_rate"] == 1.0
    assert load_demos(target).task == "window-open"


def test_run_collect_rejects_a_missing_expert_path(tmp_path) -> None:
    cfg = _cfg(tmp_path, "env=cartpole", "expert=ppo", f"expert.path={tmp_path}/none.zip")
    with pytest.raises(FileNotFoundError, match=r"none\.zip"):
        run_collect(cfg)
