"""GAMA-PA as a row of Table 3.3 (`dtail.experiments.protocols.domain`): a tiny run of
dail_pendulum_cartpole writes its entry (zero-shot), resumes after an interruption to the
uninterrupted result, and bad settings are refused before any work."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir

from dtail.baselines import GAMAPA
from dtail.cli import config_dir
from dtail.data import save_demos
from dtail.experiments.protocols import DOMAIN_ADAPTATION, methods, run_domain_adaptation
from dtail.validation import config_problems

sys.path.insert(0, str(Path(__file__).parent / "agents"))
from controllers import collect  # tests/agents/controllers.py

TINY = "gama_agent={hidden: [16], state_map_hidden: [16], action_map_hidden: [8], batch_size: 32}"


def compose_cfg(*overrides: str):
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides))


@pytest.fixture(scope="module")
def pendulum_file(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("demos")
    return save_demos(collect("pendulum", 2, 0), folder / "pendulum.npz")


def overrides(demos: Path, out: Path, *extra: str) -> list[str]:
    return [
        "experiment=dail_pendulum_cartpole",
        'methods=["GAMA-PA"]',
        "demos.expert.kind=file",
        f"+demos.expert.path={demos}",
        "demos.n=2",
        "budget.gama_iterations=20",
        "budget.gama_bc_epochs=3",
        "eval.episodes=2",
        TINY,
        f"output_dir={out}",
        *extra,
    ]


@pytest.fixture(autouse=True)
def one_thread():
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def test_gama_pa_is_a_row_of_tables_3_3_and_3_4_in_every_domain_config() -> None:
    assert "GAMA-PA" in methods(DOMAIN_ADAPTATION)
    names = list(methods(DOMAIN_ADAPTATION))
    assert names.index("DAIL-GAN (untrained D)") < names.index("GAMA-PA") < names.index("TRPO")
    for name in (
        "dail_pendulum_acrobot",
        "dail_pendulum_cartpole",
        "dail_acrobot_cartpole",
        "dail_door_friction4",
        "dail_hammer_mass1",
    ):
        cfg = compose_cfg(f"experiment={name}")
        assert "GAMA-PA" in cfg.methods and cfg.gama_agent is None
        assert int(cfg.budget.gama_iterations) > 0 and int(cfg.budget.gama_bc_epochs) > 0
        assert config_problems(cfg, overrides=[]) == []


def test_bad_gama_settings_are_refused_before_work(pendulum_file, tmp_path) -> None:
    out = tmp_path / "run"
    problems = config_problems(
        compose_cfg(
            *overrides(pendulum_file, out, "budget.gama_iterations=0", "++gama_agent.adv_weight=-1")
        ),
        overrides=[],
    )
    assert any(p.startswith("budget.gama_iterations") for p in problems), problems
    assert any("gama_agent.adv_weight must be >= 0" in p for p in problems), problems
    problems = config_problems(
        compose_cfg(*overrides(pendulum_file, out, "learner_domain.name=cartpole-continuous")),
        overrides=[],
    )
    assert any(
        "GAMA-PA cannot run in domain adaptation pendulum → cartpole-continuous" in p
        for p in problems
    )
    assert not out.exists()


def test_a_tiny_gama_pa_row_runs_and_resumes(pendulum_file, tmp_path, monkeypatch) -> None:
    straight = run_domain_adaptation(compose_cfg(*overrides(pendulum_file, tmp_path / "a")))
    entry = straight["methods"]["GAMA-PA"]
    assert entry["demos"] == "zero-shot; BC in the expert domain through the learned maps"
    assert entry["env_steps"] == 0 and entry["iterations"] == 20 and entry["epochs"] == 3
    assert entry["alignment_tasks"] == ["lean-left", "lean-right"]
    learner = entry["learner"]
    assert learner["env_name"] == "cartpole" and learner["n_episodes"] == 2
    md = (tmp_path / "a" / "results.md").read_text()
    assert "| GAMA-PA |" in md and "[144.03 ± 89.09]" in md
    # interrupted after the alignment, before the BC: the rerun continues from gama.pt
    original = GAMAPA.fit_policy

    def interrupted(self, *args, **kwargs):
        raise RuntimeError("interrupted")

    monkeypatch.setattr(GAMAPA, "fit_policy", interrupted)
    cfg = compose_cfg(*overrides(pendulum_file, tmp_path / "b"))
    with pytest.raises(RuntimeError, match="interrupted"):
        run_domain_adaptation(cfg)
    half = GAMAPA.load(tmp_path / "b" / "checkpoints" / "gama.pt")
    assert half.iterations == 20 and half.policy_epochs == 0
    monkeypatch.setattr(GAMAPA, "fit_policy", original)
    resumed = run_domain_adaptation(cfg)["methods"]["GAMA-PA"]
    for key in ("returns", "successes", "lengths"):
        assert resumed["learner"][key] == learner[key]
    a, b = (GAMAPA.load(tmp_path / n / "checkpoints" / "gama.pt") for n in ("a", "b"))
    obs = np.random.default_rng(0).normal(0, 0.05, (32, 4)).astype(np.float32)
    assert np.array_equal(a.predict(obs)[0], b.predict(obs)[0])
    for m in GAMAPA._MODULES:
        for x, y in zip(
            getattr(a, m).state_dict().values(), getattr(b, m).state_dict().values(), strict=True
        ):
            assert torch.equal(x, y), m
    # a finished row is not fitted again
    monkeypatch.setattr(GAMAPA, "fit_alignment", interrupted)
    again = run_domain_adaptation(cfg)["methods"]["GAMA-PA"]
    assert (
        again
        == json.loads((tmp_path / "b" / "result.json").read_text())["metrics"]["methods"]["GAMA-PA"]
    )
