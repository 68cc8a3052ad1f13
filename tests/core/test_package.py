"""Package-level checks: the public API, the type stubs against the built module, the CLI."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

import dtail


def test_public_api_is_importable() -> None:
    for name in dtail.__all__:
        assert hasattr(dtail, name), name
    assert dtail.__version__ == dtail._rust.__version__
    assert (Path(dtail.__file__).parent / "py.typed").exists()


def test_stubs_match_the_built_module(tmp_path) -> None:
    pytest.importorskip("mypy")
    # run outside the source tree so that the installed package (with its built module) is used
    result = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "dtail._rust", "--ignore-missing-stub"],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert result.returncode == 0, result.stdout + result.stderr


def _dtail_cmd() -> list[str]:
    exe = Path(sys.executable).parent / "dtail"
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "dtail.cli"]


def test_cli_help_lists_config_groups_from_any_folder(tmp_path) -> None:
    result = subprocess.run(
        [*_dtail_cmd(), "--help"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
        env={**os.environ, "HYDRA_FULL_ERROR": "1"},
    )
    assert result.returncode == 0, result.stderr
    out = result.stdout
    assert "Configuration groups" in out
    for group in ("env", "agent", "expert", "schedule", "experiment"):
        assert f"{group}:" in out, out


def test_every_experiment_config_composes() -> None:
    from hydra import compose, initialize_config_dir

    from dtail.cli import JOBS, config_dir

    experiments = sorted(p.stem for p in (config_dir() / "experiment").glob("*.yaml"))
    assert experiments
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        for name in experiments:
            cfg = compose(config_name="config", overrides=[f"experiment={name}"])
            assert cfg.job in JOBS and cfg.job != "info", (name, cfg.job)


def test_agent_presets_compose_and_validate() -> None:
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from dtail.agents import DTAILGANConfig, GAILConfig
    from dtail.cli import config_dir

    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        thesis = compose(config_name="config", overrides=["agent=dtail_gan_thesis"])
        ours = compose(config_name="config", overrides=["experiment=dtail_pendulum_cartpole"])
    t = DTAILGANConfig.from_dict(OmegaConf.to_container(thesis.agent, resolve=True))
    assert (t.lr, t.disc_input, t.ppo_bc_weight, t.distill_weight) == (1e-4, "action", 0.0, 0.0)
    assert not t.task_heads and t.selection == "final"
    o = DTAILGANConfig.from_dict(OmegaConf.to_container(ours.agent, resolve=True))
    th = DTAILGANConfig.from_dict(OmegaConf.to_container(ours.thesis_agent, resolve=True))
    g = GAILConfig.from_dict(OmegaConf.to_container(ours.gail_agent, resolve=True))
    assert o.ppo_bc_weight == 20.0 and o.task_heads and o.selection != "oracle"
    assert th.lr == 1e-4 and th.gamma == o.gamma == g.gamma == 0.9  # the task settings
    assert g.ppo_bc_weight == 0.0 and g.selection == "final"


def test_unknown_experiment_is_a_clear_error(tmp_path) -> None:
    result = subprocess.run(
        [*_dtail_cmd(), "experiment=nope"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    assert result.returncode != 0
    assert "nope" in result.stderr and "experiment" in result.stderr
