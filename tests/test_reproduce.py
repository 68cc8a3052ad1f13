"""`python -m dtail.experiments.reproduce`: the one command behind every table. Its
experiments compose, validate and run every row of their table; no table experiment is left
out; the commands it runs; bad arguments."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

from dtail.cli import config_dir, experiments
from dtail.eval.tables import (
    ADROIT_DOMAIN_EXPERIMENTS,
    DOMAIN_EXPERIMENTS,
    DOMAIN_METHODS,
    METHODS,
    TASK_EXPERIMENTS,
    TASK_METHODS,
    experiment_key,
)
from dtail.experiments import reproduce
from dtail.validation import config_problems

#: Table rows a table experiment does not run, and why.
NOT_RUN = {
    ("3.3", "GAIL"): "refused: the two domains have different spaces on every pair",
    ("3.3", "BC"): "refused: the two domains have different spaces on every pair",
}
ROWS = {"3.3": DOMAIN_METHODS, "3.4": DOMAIN_METHODS, "4.3": TASK_METHODS, "5.3-5.6": METHODS}


def compose_cfg(name: str):
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return compose(config_name="config", overrides=[f"experiment={name}", "seed=0"])


@pytest.mark.parametrize(
    ("table", "name"),
    [
        (t, n)
        for source in (reproduce.TABLE_EXPERIMENTS, reproduce.ADROIT_EXPERIMENTS)
        for t, names in source.items()
        for n in names
    ],
)
def test_each_experiment_validates_and_runs_every_row_of_its_table(table, name) -> None:
    cfg = compose_cfg(name)
    problems = config_problems(cfg, overrides=[])
    if name in reproduce.experiments(adroit=True)[len(reproduce.experiments()) :]:
        # Door / Hammer need demonstrations that the user points to (issue 14)
        problems = [p for p in problems if "_expert.path must name" not in p]
    assert problems == []
    expected = {m for m in ROWS[table] if (table, m) not in NOT_RUN}
    assert set(cfg.methods) == expected, name
    assert int(cfg.eval.episodes) == 100


def test_no_table_experiment_is_left_out() -> None:
    listed = set(reproduce.experiments(adroit=True))
    for name in experiments():
        column = compose_cfg(name).get("experiment_name")
        in_a_table = (
            column in DOMAIN_EXPERIMENTS
            or column in ADROIT_DOMAIN_EXPERIMENTS
            or column in TASK_EXPERIMENTS
            or (column is not None and experiment_key(str(column)) is not None)
        )
        assert not in_a_table or name in listed, name
    assert listed <= set(experiments())
    assert not {e for e in reproduce.experiments() if "door" in e or "hammer" in e}


def test_the_commands(tmp_path: Path) -> None:
    sweep, report = reproduce.commands(
        seeds=[0, 2], out=tmp_path / "t", jobs=3, update_docs="docs/results.md", overrides=["a=1"]
    )
    assert sweep[sweep.index("-m") + 1].startswith("experiment=dail_pendulum_acrobot,")
    assert "seed=0,2" in sweep and f"hydra.sweep.dir={tmp_path / 't'}" in sweep
    assert "hydra/launcher=joblib_local" in sweep and "hydra.launcher.n_jobs=3" in sweep
    assert sweep[-1] == "a=1"
    assert report[1:4] == ["-m", "dtail.eval.aggregate", str(tmp_path / "t")]
    assert report[-2:] == ["--update-docs", "docs/results.md"]
    ray, _ = reproduce.commands(seeds=[0], out="x", launcher="ray", adroit=True)
    assert "hydra/launcher=ray" in ray and not any("n_jobs" in a for a in ray)
    assert ray[ray.index("-m") + 1].endswith(
        ",dail_door_friction4,dail_hammer_mass1,tail_door_hammer,dtail_door_hammer"
    )
    with pytest.raises(ValueError, match="launcher must be one of"):
        reproduce.commands(seeds=[0], out="x", launcher="slurm")
    with pytest.raises(ValueError, match="jobs must be an integer >= 1"):
        reproduce.commands(seeds=[0], out="x", jobs=0)
    with pytest.raises(ValueError, match="seeds must not be empty"):
        reproduce.commands(seeds=[], out="x")


def test_the_command_line(tmp_path: Path) -> None:
    cmd = [sys.executable, "-m", "dtail.experiments.reproduce"]
    dry = subprocess.run(
        [*cmd, "--dry-run", "--out", "t", "--seeds", "1"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=True,
    )
    lines = dry.stdout.splitlines()
    assert len(lines) == 2 and all(line.startswith("$ ") for line in lines)
    assert "seed=1" in lines[0] and "dtail.eval.aggregate t --out t/report.md" in lines[1]
    assert not (tmp_path / "t").exists()  # a dry run runs nothing
    bad = subprocess.run(
        [*cmd, "--dry-run", "--seeds", "0,0"], cwd=tmp_path, capture_output=True, text=True
    )
    assert bad.returncode == 2 and "seeds must be distinct integers" in bad.stderr
