"""The continual experiment (`dtail experiment=continual_metaworld`) on tiny budgets: three
tasks, its result files and metric shapes, resuming a finished folder, config checks."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir

sys.path.insert(0, str(Path(__file__).parent / "agents"))
from controllers import collect

from dtail.cli import config_dir, run_job
from dtail.data import save_demos
from dtail.experiments.continual import partial_summary
from dtail.validation import config_problems

TINY = [
    f"agent.{k}"
    for k in (
        "n_envs=2",
        "n_steps=32",
        "n_epochs=1",
        "batch_size=32",
        "disc_batch_size=32",
        "aux_steps=1",
        "eval_every=0",
        "selection=final",
    )
]


@pytest.fixture(autouse=True, scope="module")
def _one_thread():
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def _compose(tmp_path: Path, *overrides: str):
    p = save_demos(collect("pendulum", 2, 0), tmp_path / "p.npz")
    c = save_demos(collect("cartpole-continuous", 2, 50), tmp_path / "c.npz")
    experts = f"[{{kind: file, path: '{p}'}}, {{kind: file, path: '{c}'}}, {{kind: scripted}}]"
    base = [
        "experiment=continual_metaworld",
        "continual.tasks=[pendulum,cartpole-continuous,window-open]",
        f"continual.experts={experts}",
        "continual.n_first=2",
        "continual.n_later=1",
        "continual.first_timesteps=64",
        "continual.task_timesteps=128",
        "continual.methods=[DTAIL-GAN,BC + ER]",
        "continual.schedules=[retention,bernoulli]",
        "bc.epochs=2",
        "eval.episodes=1",
        f"+demos.cache_dir={tmp_path / 'cache'}",
        f"output_dir={tmp_path / 'run'}",
    ]
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return compose(config_name="config", overrides=[*base, *TINY, *overrides])


def test_continual_runs_tiny_and_resumes(tmp_path) -> None:
    cfg = _compose(tmp_path)
    result = run_job(cfg, overrides=[])
    run = tmp_path / "run"
    rows = result["rows"]
    assert list(rows) == ["DTAIL-GAN (retention)", "DTAIL-GAN (bernoulli)", "BC + ER"]
    # task 0 is trained once for both DTAIL-GAN rows: the same source policy
    a, b = (rows[f"DTAIL-GAN ({s})"]["stages"][0] for s in ("retention", "bernoulli"))
    assert a["row"] == b["row"] and a["env_steps"] == b["env_steps"] == 64
    assert (run / "checkpoints" / "dtail-gan-task0.pt").exists()
    assert result["review_comparison"]["bernoulli_reviews"] == sum(
        map(sum, rows["DTAIL-GAN (bernoulli)"]["reviews_per_task"])
    )
    for name, r in rows.items():
        m = np.array([[np.nan if v is None else v for v in row] for row in r["accuracy_matrix"]])
        assert m.shape == (3, 3)
        # measured: the lower triangle, and task 1 zero-shot after task 0 only where the
        # spaces match (pendulum 3/1 → cartpole 4/1 do not, cartpole → window-open neither)
        assert np.all(np.isfinite(m[np.tril_indices(3)])), name
        assert np.all(np.isnan(m[np.triu_indices(3, 1)])), name
        assert np.all((m[np.isfinite(m)] >= 0) & (m[np.isfinite(m)] <= 1))
        assert 0 <= r["average_final_success"] <= 1
        assert -1 <= r["bwt"] <= 1 and r["fwt_gem"] is None  # no zero-shot cell here
        assert len(r["initial_success"]) == 3
    dtail = rows["DTAIL-GAN (retention)"]
    assert [len(x) for x in dtail["reviews_per_task"]] == [0, 1, 2]
    assert dtail["reviews_total"] == sum(map(sum, dtail["reviews_per_task"]))
    assert dtail["env_steps"] == 64 + 128 + 128
    saved = json.loads((run / "result.json").read_text())
    assert saved["metrics"]["tasks"] == ["pendulum", "cartpole-continuous", "window-open"]
    assert (run / "accuracy_matrix.png").stat().st_size > 1000
    assert "DTAIL-GAN (retention)" in (run / "results.md").read_text()
    stages = json.loads((run / "stages.json").read_text())
    assert "dtail-gan-retention/task2" in stages and "bc-er/task2/eval0" in stages
    summary = partial_summary(run)
    assert "- dtail-gan-retention: final" in summary and "- bc-er: final" in summary
    # a rerun of the same command in the same folder resumes: every stage is reused
    again = run_job(_compose(tmp_path), overrides=[])
    for name in rows:
        assert again["rows"][name]["accuracy_matrix"] == rows[name]["accuracy_matrix"]
        assert again["rows"][name]["stages"] == rows[name]["stages"]


def test_continual_config_problems(tmp_path) -> None:
    cfg = _compose(
        tmp_path,
        "continual.tasks=[pendulum,pendulum,nope]",
        "continual.methods=[DTAIL-GAN,Magic]",
        "continual.schedules=[sometimes]",
        "continual.n_later=0",
    )
    problems = "\n".join(config_problems(cfg, overrides=[]))
    for part in ("unknown tasks ['nope']", "repeats a task", "'Magic'", "'sometimes'", "n_later"):
        assert part in problems, part
    bad = _compose(tmp_path, "continual.schedule_params.retention.threshold=2.0")
    assert "threshold" in "\n".join(config_problems(bad, overrides=[]))
    assert config_problems(_compose(tmp_path), overrides=[]) == []


def test_the_never_row_keeps_distillation_and_fine_tuning_drops_it(tmp_path) -> None:
    from dtail.experiments.continual import _Run, row_names

    cfg = _compose(tmp_path, "continual.schedules=[never]", "agent.distill_weight=1.0")
    assert config_problems(cfg, overrides=[]) == []
    assert row_names(["DTAIL-GAN", "DTAIL-GAN + fine-tuning"], ["never"]) == [
        "DTAIL-GAN (never)",
        "DTAIL-GAN + fine-tuning",
    ]
    run = _Run.__new__(_Run)
    run.cfg = cfg
    assert run._agent_config(finetune=False).distill_weight == 1.0
    assert run._agent_config(finetune=True).distill_weight == 0.0
