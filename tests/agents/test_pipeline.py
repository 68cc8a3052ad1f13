"""The chapter-5 pipeline end to end on tiny budgets: runs, checkpoints, resumes from its
stages, writes result.json, results.md and plots; bad configurations fail clearly."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from controllers import collect
from hydra import compose, initialize_config_dir

from dtail.cli import config_dir
from dtail.data import save_demos
from dtail.pipeline import run_dtail_experiment

TINY_AGENT = [
    "agent.n_envs=2",
    "agent.n_steps=32",
    "agent.n_epochs=2",
    "agent.batch_size=32",
    "agent.disc_batch_size=64",
    "agent.aux_batch_size=32",
    "agent.aux_steps=1",
    "agent.eval_every=2",
    "agent.eval_episodes=1",
]


def tiny_overrides(tmp_path, *extra: str) -> list[str]:
    """The Pendulum → CartPole experiment on tiny budgets, with demos saved in tmp_path."""
    src = save_demos(collect("pendulum", 3, 0), tmp_path / "pendulum.npz")
    tgt = save_demos(collect("cartpole-continuous", 2, 50), tmp_path / "cartpole.npz")
    return [
        "experiment=dtail_pendulum_cartpole",
        f"+demos.source_expert.path={src}",
        "demos.source_expert.kind=file",
        f"+demos.target_expert.path={tgt}",
        "demos.target_expert.kind=file",
        "budget.source_timesteps=128",
        "budget.adapt_timesteps=128",
        "eval.episodes=2",
        'methods=["DTAIL-GAN","DTAIL-GAN + fine-tuning"]',
        *TINY_AGENT,
        *extra,
    ]


TINY_ROWS = [
    *(o.replace("agent.", "thesis_agent.") for o in TINY_AGENT),
    *(o.replace("agent.", "gail_agent.") for o in TINY_AGENT if "aux" not in o),
    "bc.epochs=2",
]


def compose_config(*overrides: str):
    """The shipped config with these overrides."""
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides))


def compose_tiny(tmp_path, *extra: str):
    return compose_config(*tiny_overrides(tmp_path, *extra), f"output_dir={tmp_path / 'run'}")


def test_pipeline_runs_writes_tables_and_resumes(tmp_path) -> None:
    cfg = compose_tiny(tmp_path)
    result = run_dtail_experiment(cfg)
    run = tmp_path / "run"
    for name in (
        "result.json",
        "results.md",
        "stages.json",
        "embeddings_tsne.png",
        "success_curves.png",
        "checkpoints/source.pt",
        "checkpoints/adapt.pt",
        "checkpoints/finetune.pt",
    ):
        assert (run / name).exists(), name
    saved = json.loads((run / "result.json").read_text())
    methods = saved["metrics"]["methods"]
    assert set(methods) == {"DTAIL-GAN", "DTAIL-GAN + fine-tuning"}
    entry = methods["DTAIL-GAN"]
    assert entry["source_before"]["n_episodes"] == 2 and "deterioration_pp" in entry
    assert methods["DTAIL-GAN + fine-tuning"]["reviews"] == 0
    assert saved["versions"]["torch"] and saved["machine"]
    md = (run / "results.md").read_text()
    assert "Table 5.3" in md and "Table 5.6" in md and "[100]" in md
    # a second run with the same folder resumes: every stage is already done
    stages = json.loads((run / "stages.json").read_text())
    again = run_dtail_experiment(cfg)
    assert json.loads((run / "stages.json").read_text()) == stages
    assert (
        again["methods"]["DTAIL-GAN"]["target_after"]
        == result["methods"]["DTAIL-GAN"]["target_after"]
    )


def test_sigkill_then_resume_reaches_the_uninterrupted_metrics(tmp_path) -> None:
    # the `dtail` job killed with SIGKILL after its first source checkpoint, then rerun in
    # the same folder, ends with the same evaluations as a run that was never interrupted
    overrides = [
        *tiny_overrides(tmp_path, "budget.source_timesteps=1280", "checkpoint_every=2"),
        'methods=["DTAIL-GAN"]',
    ]
    exe = Path(sys.executable).parent / "dtail"
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "dtail.cli"]

    def job(name: str) -> subprocess.Popen:
        run = [*cmd, *overrides, f"hydra.run.dir={tmp_path / name}"]
        return subprocess.Popen(run, cwd=tmp_path, stdout=subprocess.DEVNULL)

    killed = job("killed")
    ckpt = tmp_path / "killed" / "checkpoints" / "source.pt"
    deadline = time.monotonic() + 300
    while not ckpt.exists() and killed.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert killed.poll() is None, "the job ended before its first checkpoint"
    killed.send_signal(signal.SIGKILL)
    killed.wait(timeout=60)
    assert not (tmp_path / "killed" / "result.json").exists()
    for name in ("killed", "straight"):
        assert job(name).wait(timeout=600) == 0, name

    def evaluations(name: str) -> dict:
        saved = json.loads((tmp_path / name / "result.json").read_text())
        entry = saved["metrics"]["methods"]["DTAIL-GAN"]
        keys = ("source_before", "source_after", "target_after")
        return {k: (entry[k]["returns"], entry[k]["successes"]) for k in keys}

    assert evaluations("killed") == evaluations("straight")


def test_pipeline_runs_the_baseline_rows(tmp_path) -> None:
    methods = '["DTAIL-GAN (thesis)","GAIL + fine-tuning","BC","BC + fine-tuning","BC (joint)"]'
    cfg = compose_tiny(tmp_path, *TINY_ROWS, f"methods={methods}")
    run_dtail_experiment(cfg)
    run = tmp_path / "run"
    saved = json.loads((run / "result.json").read_text())["metrics"]["methods"]
    assert list(saved) == [
        "DTAIL-GAN (thesis)",
        "GAIL + fine-tuning",
        "BC",
        "BC + fine-tuning",
        "BC (joint)",
    ]
    for name in (
        "source_thesis",
        "adapt_thesis",
        "gail_source",
        "gail_finetune",
        "bc_source",
        "bc_target",
        "bc_finetune",
        "bc_joint",
    ):
        assert (run / "checkpoints" / f"{name}.pt").exists(), name
    assert saved["BC"]["deterioration_pp"] == 0.0 and saved["BC"]["epochs"] == 2
    assert saved["GAIL + fine-tuning"]["env_steps"] == 128
    assert saved["DTAIL-GAN (thesis)"]["selection"] == "final"
    md = (run / "results.md").read_text()
    for row in ("| DTAIL-GAN (thesis) |", "| GAIL + fine-tuning |", "| BC (joint) |"):
        assert row in md, row
    again = run_dtail_experiment(cfg)  # every stage done: the same numbers, nothing retrained
    assert again["methods"]["BC"] == saved["BC"]


def test_oracle_selection_is_named_in_results(tmp_path) -> None:
    cfg = compose_tiny(tmp_path, "agent.selection=oracle", 'methods=["DTAIL-GAN"]')
    result = run_dtail_experiment(cfg)
    assert list(result["methods"]) == ["DTAIL-GAN [oracle selection]"]
    assert "DTAIL-GAN [oracle selection]" in (tmp_path / "run" / "results.md").read_text()


def test_a_variant_labels_the_rows_and_the_aggregate_keeps_them_apart(tmp_path) -> None:
    from dtail.eval.aggregate import aggregate

    cfg = compose_tiny(tmp_path, "variant=2M", 'methods=["DTAIL-GAN"]')
    result = run_dtail_experiment(cfg)
    assert list(result["methods"]) == ["DTAIL-GAN [2M]"]
    assert "| DTAIL-GAN [2M] |" in (tmp_path / "run" / "results.md").read_text()
    tables = aggregate(tmp_path / "run").thesis_tables()
    assert "| DTAIL-GAN [2M] | 0.0 ± 0.0 [100] |" in tables  # its own row
    assert "| DTAIL-GAN | — [100] |" in tables  # the preset's row: the thesis figure only


def test_unknown_method_is_refused_before_work(tmp_path) -> None:
    cfg = compose_tiny(tmp_path, 'methods=["FOO"]')
    with pytest.raises(SystemExit, match="unknown methods"):
        run_dtail_experiment(cfg)
    assert not (tmp_path / "run" / "checkpoints").exists()


def test_pipeline_refuses_a_run_folder_of_another_configuration(tmp_path) -> None:
    run_dtail_experiment(compose_tiny(tmp_path))
    with pytest.raises(SystemExit, match=r"other settings(.|\n)*agent\.lr: 0\.001 → 0\.123"):
        run_dtail_experiment(compose_tiny(tmp_path, "agent.lr=0.123"))


def test_door_hammer_without_demonstrations_says_how_to_get_them(tmp_path) -> None:
    # a Minari source named without a path (the default collects with the scripted experts)
    cfg = compose_config(
        "experiment=dtail_door_hammer",
        f"output_dir={tmp_path}",
        "demos.source_expert.kind=minari",
        "+demos.source_expert.path=null",
    )
    with pytest.raises(SystemExit, match="Minari"):
        run_dtail_experiment(cfg)


def test_scripted_experts_give_no_ppo_row(tmp_path) -> None:
    """The PPO row evaluates a *trained* source expert; demonstrations collected from scripted
    experts (WindowOpen's policy, the Adroit controllers) have none, so the row is left out
    instead of reporting the scripted policy as "PPO"."""
    cfg = compose_config(
        "experiment=dtail_windowopen_windowclose",
        f"output_dir={tmp_path / 'run'}",
        f"demos.cache_dir={tmp_path / 'cache'}",
        "demos.n_source=1",
        "demos.n_target=1",
        "eval.episodes=1",
        'methods=["PPO","BC"]',
        "bc.epochs=1",
    )
    result = run_dtail_experiment(cfg)
    assert list(result["methods"]) == ["BC"]
