"""The data-efficiency experiment on tiny budgets, and the subsampling it uses."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

sys.path.insert(0, str(Path(__file__).parent / "agents"))
from controllers import collect

from dtail.cli import config_dir
from dtail.data import save_demos
from dtail.experiments.data_efficiency import merge, run_data_efficiency, subsample

TINY = [
    f"{node}.{k}"
    for node in ("agent", "thesis_agent", "gail_agent")
    for k in (
        "n_envs=2",
        "n_steps=32",
        "n_epochs=1",
        "batch_size=32",
        "disc_batch_size=32",
        "eval_every=0",
    )
] + ["agent.aux_steps=1", "thesis_agent.aux_steps=1", "agent.selection=final"]


def test_subsample_keeps_every_kth_pair() -> None:
    demos = collect("pendulum", 2, 0)
    sub = subsample(demos, 20, seed=0)
    for full, part in zip(demos, sub, strict=True):
        assert len(part) == len(range(0, len(full), 20)) or len(part) == len(full) // 20
        rows = {tuple(r) for r in np.asarray(full.obs[:-1])}
        assert all(tuple(r) in rows for r in np.asarray(part.obs[:-1]))
    assert subsample(demos, 1, seed=0) is demos
    with pytest.raises(ValueError, match="every"):
        subsample(demos, 0, seed=0)


def _compose(tmp_path, n_demos: int, *overrides: str):
    src = save_demos(collect("pendulum", n_demos, 0), tmp_path / "p.npz")
    tgt = save_demos(collect("cartpole-continuous", n_demos, 50), tmp_path / "c.npz")
    files = [
        "experiment=data_efficiency",
        "demos.source_expert.kind=file",
        f"+demos.source_expert.path={src}",
        "demos.target_expert.kind=file",
        f"+demos.target_expert.path={tgt}",
        f"output_dir={tmp_path / 'run'}",
    ]
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return compose(config_name="config", overrides=[*files, *overrides])


def test_data_efficiency_runs_tiny(tmp_path) -> None:
    cfg = _compose(
        tmp_path,
        2,
        "data_efficiency.n_demos=[1,2]",
        "data_efficiency.subsample=[1,20]",
        "data_efficiency.seeds=[0]",
        "budget.source_timesteps=64",
        "budget.adapt_timesteps=64",
        "bc.epochs=2",
        "eval.episodes=1",
        *TINY,
    )
    result = run_data_efficiency(cfg)
    cells = {(r["method"], r["task"], r["n_demos"], r["subsample"]) for r in result["records"]}
    assert len(cells) == 4 * 2 * 2 * 2  # methods × tasks × n × subsampling
    run = tmp_path / "run"
    md = (run / "results.md").read_text()
    assert "| 2 | 20 |" in md and "DTAIL-GAN (thesis)" in md
    assert (run / "data_efficiency.png").stat().st_size > 0
    saved = json.loads((run / "result.json").read_text())
    assert saved["metrics"]["summary"]
    merged = merge(tmp_path, out=tmp_path / "merged")
    assert merged == md and (tmp_path / "merged" / "data_efficiency.png").exists()
    # a later run of the same cells (another folder, other numbers) does not count again
    for r in saved["metrics"]["records"]:
        r["success"] = 1.0 - r["success"]
    (tmp_path / "zz_again").mkdir()
    (tmp_path / "zz_again" / "result.json").write_text(json.dumps(saved))
    assert merge(tmp_path, out=tmp_path / "merged2") == md


def test_adversarial_methods_skip_where_bc_is_good(tmp_path) -> None:
    cfg = _compose(
        tmp_path,
        1,
        "data_efficiency.n_demos=[1]",
        "data_efficiency.subsample=[1]",
        "data_efficiency.seeds=[0]",
        "data_efficiency.adversarial_where_bc_below=-1",  # BC is never below: skip all
        "bc.epochs=1",
        "eval.episodes=1",
    )
    result = run_data_efficiency(cfg)
    assert {r["method"] for r in result["records"]} == {"BC"}
