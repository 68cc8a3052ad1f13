"""Pooling runs made apart (`dtail.eval.aggregate.pool`), the one report of every table and
its generated block in a page (`dtail.eval.aggregate.docs`), and their command lines."""

from __future__ import annotations

import json
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from dtail.eval import AdaptationReport, EvalResult, method_summary, source_summary, write_result
from dtail.eval.aggregate import aggregate, tables_report, update_docs
from dtail.eval.aggregate.docs import BEGIN_MARKER, END_MARKER
from dtail.eval.aggregate.pool import load_manifest, pool


def fake_eval(env: str, rate: float, n: int = 10) -> EvalResult:
    k = round(rate * n)
    return EvalResult(
        env_name=env,
        n_episodes=n,
        success_rate=k / n,
        mean_return=1.0,
        std_return=0.0,
        returns=(1.0,) * n,
        successes=(True,) * k + (False,) * (n - k),
        lengths=(200,) * n,
        seeds=tuple(range(n)),
        wall_time_s=1.0,
        seed=0,
    )


def write_runs(root: Path, methods: dict[str, float], seeds=(0, 1)) -> None:
    """One result.json per seed (dtail_pendulum_cartpole) with the given methods, each
    keeping `rate` of the source after adaptation."""
    for seed in seeds:
        metrics = {}
        for method, rate in methods.items():
            if method == "PPO":
                metrics[method] = source_summary(fake_eval("pendulum", rate), wall_time_s=1.0)
                continue
            report = AdaptationReport(
                source_task="pendulum",
                target_task="cartpole-continuous",
                method=method,
                source_before=fake_eval("pendulum", 1.0),
                source_after=fake_eval("pendulum", rate),
                target_after=fake_eval("cartpole-continuous", 1.0),
                wall_time_s=10.0,
                env_steps=10_000,
            )
            metrics[method] = method_summary(report)
        write_result(
            root / str(seed) / "result.json",
            experiment="dtail_pendulum_cartpole",
            config={"seed": seed},
            seeds=seed,
            metrics=metrics,
            wall_time_s=1.0,
            env_steps=1,
        )


def test_files_of_one_experiment_and_seed_pool_their_methods(tmp_path: Path) -> None:
    write_runs(tmp_path / "a", {"DTAIL-GAN": 0.9})
    write_runs(tmp_path / "b", {"BC": 1.0, "PPO": 1.0})
    result = aggregate(tmp_path)
    assert result.methods("dtail_pendulum_cartpole") == ["DTAIL-GAN", "BC", "PPO"]
    assert result.seeds[("dtail_pendulum_cartpole", "BC")] == (0, 1)
    write_runs(tmp_path / "c", {"BC": 0.5})
    with pytest.raises(ValueError, match="both hold experiment 'dtail_pendulum_cartpole' seed 0"):
        aggregate(tmp_path)


def test_pool_keeps_the_listed_methods_of_each_folder(tmp_path: Path) -> None:
    write_runs(tmp_path / "runs" / "new", {"DTAIL-GAN": 0.9, "BC": 0.2})
    write_runs(tmp_path / "runs" / "old", {"DTAIL-GAN": 0.1, "BC": 1.0})
    manifest = tmp_path / "docs" / "sources.yaml"
    manifest.parent.mkdir()
    manifest.write_text(
        "- {folder: ../runs/new, methods: [DTAIL-GAN]}\n- {folder: ../runs/old, methods: [BC]}\n"
    )
    written = pool(manifest, tmp_path / "pooled")
    assert len(written) == 4
    data = json.loads(written[0].read_text())
    assert set(data["metrics"]) == {"DTAIL-GAN"} and data["pooled_from"].endswith("result.json")
    result = aggregate(tmp_path / "pooled")
    deterioration = result.get("dtail_pendulum_cartpole", "DTAIL-GAN", "deterioration_pp")
    assert deterioration is not None and deterioration.mean == pytest.approx(10.0)
    bc = result.get("dtail_pendulum_cartpole", "BC", "deterioration_pp")
    assert bc is not None and bc.mean == pytest.approx(0.0)
    # errors: out not empty, a method a folder lacks, one row from two folders, bad manifests
    with pytest.raises(FileExistsError, match="not empty"):
        pool(manifest, tmp_path / "pooled")
    with pytest.raises(ValueError, match=r"has method\(s\) \['GAIL'\]"):
        pool([{"folder": tmp_path / "runs" / "new", "methods": ["GAIL"]}], tmp_path / "p2")
    twice = [{"folder": tmp_path / "runs" / f, "methods": ["BC"]} for f in ("new", "old")]
    with pytest.raises(ValueError, match="both give experiment 'dtail_pendulum_cartpole'"):
        pool(twice, tmp_path / "p3")
    assert not (tmp_path / "p2").exists() and not (tmp_path / "p3").exists()
    with pytest.raises(FileNotFoundError, match="is not a folder"):
        pool([{"folder": tmp_path / "nope", "methods": ["BC"]}], tmp_path / "p4")
    manifest.write_text("- {folder: ../runs/new}\n")
    with pytest.raises(ValueError, match="exactly the keys 'folder' and 'methods'"):
        load_manifest(manifest)


def page_text(block: str = "old tables\n") -> str:
    return f"# Results\n\nintro\n\n{BEGIN_MARKER}\n{block}{END_MARKER}\n\nhand-written notes\n"


def test_the_report_replaces_only_the_generated_block(tmp_path: Path) -> None:
    write_runs(tmp_path / "runs", {"DTAIL-GAN": 0.9, "PPO": 1.0})
    report = tables_report(tmp_path / "runs")
    assert "### Table 5.3" in report and "| DTAIL-GAN | 100.0 ± 0.0 [100] |" in report
    assert "- dtail_pendulum_cartpole: seeds [0, 1] (every row)" in report
    page = tmp_path / "results.md"
    page.write_text(page_text())
    page.chmod(0o644)
    update_docs(page, report)
    text = page.read_text()
    assert text.startswith("# Results\n\nintro\n\n" + BEGIN_MARKER + "\n")
    assert text.endswith(END_MARKER + "\n\nhand-written notes\n")
    assert "old tables" not in text and report in text
    assert stat.S_IMODE(page.stat().st_mode) == 0o644
    update_docs(page, report)
    assert page.read_text() == text  # idempotent
    for bad in ("no markers\n", page_text() + BEGIN_MARKER + "\n"):
        page.write_text(bad)
        with pytest.raises(ValueError, match="exactly once"):
            update_docs(page, report)
        assert page.read_text() == bad  # unchanged
    page.write_text(f"{END_MARKER}\n{BEGIN_MARKER}\n")
    with pytest.raises(ValueError, match="comes before"):
        update_docs(page, report)
    other = tmp_path / "other"
    (other / "0").mkdir(parents=True)
    (other / "0" / "result.json").write_text(
        json.dumps({"experiment": "quickstart", "seed": 0, "methods": {"PPO": {"x": 1}}})
    )
    with pytest.raises(ValueError, match="is a row of"):
        tables_report(other)


def test_the_command_lines(tmp_path: Path) -> None:
    write_runs(tmp_path / "runs" / "a", {"DTAIL-GAN": 0.9})
    (tmp_path / "sources.yaml").write_text("- {folder: runs/a, methods: [DTAIL-GAN]}\n")
    (tmp_path / "results.md").write_text(page_text())
    run = {"cwd": tmp_path, "capture_output": True, "text": True}
    pooled = subprocess.run(
        [sys.executable, "-m", "dtail.eval.aggregate.pool", "sources.yaml", "pooled"], **run
    )
    assert pooled.returncode == 0 and "wrote 2 result files under pooled" in pooled.stdout
    cmd = [sys.executable, "-m", "dtail.eval.aggregate", "pooled", "--update-docs", "results.md"]
    done = subprocess.run(cmd, **run)
    assert done.returncode == 0 and "updated results.md" in done.stdout
    assert "### Table 5.4" in (tmp_path / "results.md").read_text()
    (tmp_path / "results.md").write_text("no block\n")
    failed = subprocess.run(cmd, **run)
    assert failed.returncode == 1 and "exactly once" in failed.stderr
    again = subprocess.run(
        [sys.executable, "-m", "dtail.eval.aggregate.pool", "sources.yaml", "pooled"], **run
    )
    assert again.returncode == 1 and "not empty" in again.stderr
