"""aggregate() over a synthetic Hydra multirun folder, and its command line."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dtail.eval import (
    AdaptationReport,
    EvalResult,
    aggregate,
    method_summary,
    source_summary,
    write_result,
)
from dtail.eval.aggregate import main


def fake_eval(env: str, rate: float, mean_return: float, n: int = 100) -> EvalResult:
    k = round(rate * n)
    return EvalResult(
        env_name=env,
        n_episodes=n,
        success_rate=k / n,
        mean_return=mean_return,
        std_return=1.0,
        returns=(mean_return,) * n,
        successes=(True,) * k + (False,) * (n - k),
        lengths=(200,) * n,
        seeds=tuple(range(n)),
        wall_time_s=1.0,
        seed=0,
    )


SOURCE_AFTER = [0.98, 0.95, 0.92]
TARGET_AFTER = [1.00, 0.99, 0.97]
WALL = [40.0, 50.0, 60.0]


def make_multirun(root: Path) -> None:
    """3 seeds as Hydra lays them out: multirun/<date>/<time>/<job>/result.json."""
    for seed in range(3):
        job = root / "2025-01-01" / "12-00-00" / str(seed)
        (job / ".hydra").mkdir(parents=True)
        (job / ".hydra" / "config.yaml").write_text(f"seed: {seed}\n")
        report = AdaptationReport(
            source_task="pendulum",
            target_task="cartpole-continuous",
            method="DTAIL-GAN",
            source_before=fake_eval("pendulum", 1.0, -150.0),
            source_after=fake_eval("pendulum", SOURCE_AFTER[seed], -160.0 - seed),
            target_after=fake_eval("cartpole-continuous", TARGET_AFTER[seed], 490.0),
            wall_time_s=WALL[seed],
            env_steps=100_000,
        )
        ppo = source_summary(fake_eval("pendulum", 1.0, -140.0 - seed), wall_time_s=5.0)
        write_result(
            job / "result.json",
            experiment="dtail_pendulum_cartpole",
            config={"seed": seed},
            seeds=seed,
            metrics={"DTAIL-GAN": method_summary(report), "PPO": ppo},
            wall_time_s=100.0,
            env_steps=300_000,
        )


def test_mean_and_std_across_seeds(tmp_path: Path) -> None:
    make_multirun(tmp_path)
    result = aggregate(tmp_path)
    assert len(result.files) == 3
    assert result.experiments() == ["dtail_pendulum_cartpole"]
    assert result.methods("dtail_pendulum_cartpole") == ["DTAIL-GAN", "PPO"]
    assert result.seeds[("dtail_pendulum_cartpole", "DTAIL-GAN")] == (0, 1, 2)

    def stats(method: str, metric: str):  # type: ignore[no-untyped-def]
        s = result.get("dtail_pendulum_cartpole", method, metric)
        assert s is not None, metric
        return s

    det = [100.0 - 100 * r for r in SOURCE_AFTER]
    assert stats("DTAIL-GAN", "deterioration_pp").mean == pytest.approx(np.mean(det))
    assert stats("DTAIL-GAN", "deterioration_pp").std == pytest.approx(np.std(det, ddof=1))
    assert stats("DTAIL-GAN", "deterioration_pp").n == 3
    pct = [100 * r for r in TARGET_AFTER]
    assert stats("DTAIL-GAN", "target_after.success_pct").mean == pytest.approx(np.mean(pct))
    assert stats("DTAIL-GAN", "target_after.success_rate").mean == pytest.approx(
        np.mean(TARGET_AFTER)
    )
    sec = [w / 100_000 * 10_000 for w in WALL]
    assert stats("DTAIL-GAN", "seconds_per_10k_steps").mean == pytest.approx(np.mean(sec))
    assert stats("DTAIL-GAN", "seconds_per_10k_steps").std == pytest.approx(np.std(sec, ddof=1))
    assert stats("DTAIL-GAN", "source_after.mean_return").mean == pytest.approx(-161.0)
    assert stats("PPO", "source.success_pct").mean == pytest.approx(100.0)
    assert result.get("dtail_pendulum_cartpole", "DTAIL-GAN", "source_before.seed") is None

    md = result.to_markdown()
    assert "## dtail_pendulum_cartpole" in md
    assert "| deterioration_pp | 5.0 ± 3.0 (3 seeds) | — |" in md
    assert "| target_after.success_pct | 98.7 ± 1.5 (3 seeds) | — |" in md
    assert ".success_rate" not in md

    rows = {r["method"]: r for r in result.thesis_rows()}
    assert rows["DTAIL-GAN"]["experiment"] == "pendulum_cartpole"
    assert rows["DTAIL-GAN"]["source_before"] == pytest.approx((100.0, 0.0))
    assert rows["PPO"]["source_before"] == pytest.approx((100.0, 0.0))
    assert rows["PPO"]["target_after"] is None
    tables = result.thesis_tables()
    assert "| DTAIL-GAN | 100.0 ± 0.0 [100] | — [94] | — [87] |" in tables
    assert "98.7 ± 1.5 [100]" in tables and "5.0 ± 3.0 [18]" in tables
    json.dumps(result.to_dict(), allow_nan=False)


def test_hand_written_methods_shape_and_errors(tmp_path: Path) -> None:
    run = tmp_path / "0"
    run.mkdir()
    (run / "result.json").write_text(
        json.dumps({"experiment": "quickstart", "seed": 0, "methods": {"PPO": {"x": {"y": 2}}}})
    )
    result = aggregate(tmp_path)
    assert result.get("quickstart", "PPO", "x.y").mean == 2.0  # type: ignore[union-attr]
    assert result.thesis_rows() == []
    dup = tmp_path / "1"
    dup.mkdir()
    (dup / "result.json").write_text((run / "result.json").read_text())
    with pytest.raises(ValueError, match="both hold experiment 'quickstart' seed 0"):
        aggregate(tmp_path)
    with pytest.raises(FileNotFoundError, match=r"no result\.json"):
        aggregate(_empty(tmp_path))
    with pytest.raises(FileNotFoundError, match="not a folder"):
        aggregate(tmp_path / "nope")


def _empty(tmp_path: Path) -> Path:
    empty = tmp_path / "empty"
    empty.mkdir()
    return empty


def test_command_line(tmp_path: Path) -> None:
    make_multirun(tmp_path / "multirun")
    cmd = [sys.executable, "-m", "dtail.eval.aggregate", "multirun"]
    shown = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, check=True)
    assert "## dtail_pendulum_cartpole" in shown.stdout
    assert "### Table 5.3" in shown.stdout
    assert shown.stderr == ""
    wrote = subprocess.run(
        [*cmd, "--out", "results.md", "--json", "agg.json"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        check=True,
    )
    assert "wrote results.md" in wrote.stdout
    assert (tmp_path / "results.md").read_text() == shown.stdout
    data = json.loads((tmp_path / "agg.json").read_text())
    assert data["experiments"]["dtail_pendulum_cartpole"]["DTAIL-GAN"]["seeds"] == [0, 1, 2]


def test_command_line_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([str(tmp_path / "nope")]) == 1
    assert "not a folder" in capsys.readouterr().err
