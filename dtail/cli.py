"""The `dtail` command: a Hydra entry point.

`dtail experiment=<name> [key=value ...]` composes `configs/config.yaml` with the chosen
experiment and runs its `job`. `dtail --help` lists the config groups; `dtail -m ...`
sweeps (e.g. `seed=0,1,2`) through Hydra's launchers.
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path
from typing import Any

import hydra
from omegaconf import DictConfig

__all__ = ["JOBS", "config_dir", "main", "run_job"]

JOBS: dict[str, str] = {
    "info": "dtail.cli:run_info",
    "collect": "dtail.experts.jobs:run_collect",
    "dtail": "dtail.pipeline:run_dtail_experiment",
    "data_efficiency": "dtail.experiments.data_efficiency:run_data_efficiency",
    "continual": "dtail.experiments.continual:run_continual",
    "domain_adaptation": "dtail.experiments.protocols:run_domain_adaptation",
    "task_adaptation": "dtail.experiments.protocols:run_task_adaptation",
}
"""Job name → `module:function` taking the composed config and returning a result dict."""


def register_configs() -> None:
    """Registers the structured configs (typed, validated) that the YAML files extend."""
    from hydra.core.config_store import ConfigStore

    from dtail.agents.dail_gan import DAILGANConfig
    from dtail.agents.dtail_gan import DTAILGANConfig
    from dtail.agents.gail import GAILConfig
    from dtail.agents.tail_gan import TAILGANConfig

    store = ConfigStore.instance()
    store.store(group="agent", name="dail_gan_schema", node=DAILGANConfig)
    store.store(group="agent", name="dtail_gan_schema", node=DTAILGANConfig)
    store.store(group="agent", name="gail_schema", node=GAILConfig)
    store.store(group="agent", name="tail_gan_schema", node=TAILGANConfig)


def config_dir() -> Path:
    """The folder of dtail's Hydra configs (inside the installed package)."""
    return Path(__file__).resolve().parent / "configs"


def experiments() -> list[str]:
    """Names of the shipped experiment configs."""
    return sorted(p.stem for p in (config_dir() / "experiment").glob("*.yaml"))


def run_info(cfg: DictConfig) -> dict[str, Any]:
    """The default job: says what can be run."""
    print("dtail: no experiment chosen. Run one with `dtail experiment=<name>`:")
    for name in experiments():
        print(f"  {name}")
    print("`dtail --help` lists every config group and option.")
    return {}


def _command_line_overrides() -> list[str] | None:
    """The Hydra overrides of the running `dtail` command (None outside one)."""
    from hydra.core.hydra_config import HydraConfig

    if not HydraConfig.initialized():
        return None
    try:
        return [str(o) for o in HydraConfig.get().overrides.task]
    except Exception:  # a config composed without its hydra node
        return None


def run_job(cfg: DictConfig, *, overrides: list[str] | None = None) -> dict[str, Any]:
    """Checks the whole config (`dtail.validation.validate_config`), then runs `cfg.job` and
    returns its result. Every problem of the config is reported at once, as a `SystemExit`
    with one message, before any expert, demonstration or training work.

    Args:
        cfg: the composed config.
        overrides: the command line's overrides (default: those of the running Hydra app,
            if any); they tell which config groups were chosen.
    """
    from dtail.validation import ConfigProblems, validate_config

    job = cfg.get("job")
    if job not in JOBS:
        raise SystemExit(f"dtail: unknown job {job!r}; known jobs: {', '.join(sorted(JOBS))}")
    module, func = JOBS[job].split(":")
    try:
        fn = getattr(importlib.import_module(module), func)
    except ImportError as e:
        raise SystemExit(f"dtail: job {job!r} is not available in this installation: {e}") from e
    try:
        validate_config(
            cfg, overrides=_command_line_overrides() if overrides is None else overrides
        )
    except ConfigProblems as e:
        raise SystemExit(str(e)) from None
    return fn(cfg)


register_configs()


@hydra.main(version_base="1.3", config_path="configs", config_name="config")
def _hydra_main(cfg: DictConfig) -> None:
    run_job(cfg)  # each job writes its own result files under cfg.output_dir


def main() -> None:
    """Console-script entry point."""
    _hydra_main()


if __name__ == "__main__":
    main()
    sys.exit(0)
