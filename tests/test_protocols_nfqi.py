"""The "NFQI + TA-TL" row of Table 4.3 in the task-adaptation protocol: a tiny run on
tail_pendulum_cartpole writes its entry (target and source evaluations, the true reward
named), resumes from its checkpoint to the uninterrupted result, and bad settings or pairs
are refused before any work."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

import dtail.baselines
from dtail.cli import config_dir
from dtail.data import save_demos
from dtail.experiments.protocols import TASK_ADAPTATION, methods, run_task_adaptation
from dtail.validation import config_problems

sys.path.insert(0, str(Path(__file__).parent / "agents"))
from controllers import collect  # tests/agents/controllers.py

ROW = "NFQI + TA-TL"
TINY = (
    "nfqi_tatl={source: {q_hidden: [16], epochs: 1, max_updates: 4, warmup_episodes: 1,"
    " episodes_per_iteration: 1}, target: {q_hidden: [16], epochs: 1, max_updates: 4,"
    " warmup_episodes: 1, episodes_per_iteration: 1}, mapping_episodes: 2, mapping_steps: 20,"
    " mapping_restarts: 1, model_hidden: [16], model_updates: 10, model_refit_updates: 2}"
)


def compose_cfg(*overrides: str):
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides))


@pytest.fixture(scope="module")
def demo_files(tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("demos")
    return {
        "pendulum": save_demos(collect("pendulum", 2, 0), folder / "pendulum.npz"),
        "cartpole-continuous": save_demos(
            collect("cartpole-continuous", 2, 50), folder / "cartpole.npz"
        ),
    }


def overrides(demo_files, out: Path, *extra: str) -> list[str]:
    return [
        "experiment=tail_pendulum_cartpole",
        f'methods=["{ROW}"]',
        "demos.source_expert.kind=file",
        f"+demos.source_expert.path={demo_files['pendulum']}",
        "demos.target_expert.kind=file",
        f"+demos.target_expert.path={demo_files['cartpole-continuous']}",
        "demos.n_source=2",
        "demos.n_target=2",
        "budget.nfqi_source_iterations=2",
        "budget.nfqi_target_iterations=3",
        "checkpoint_every=1",
        "eval.episodes=2",
        TINY,
        f"output_dir={out}",
        *extra,
    ]


def test_the_row_is_registered_and_listed_in_the_tail_configs() -> None:
    assert ROW in methods(TASK_ADAPTATION)
    for name in ("tail_pendulum_cartpole", "tail_windowopen_windowclose", "tail_door_hammer"):
        cfg = compose_cfg(f"experiment={name}")
        assert ROW in list(cfg.methods)
        assert config_problems(cfg, overrides=[]) == []


def test_the_row_runs_tiny_and_resumes(demo_files, tmp_path, monkeypatch) -> None:
    out = tmp_path / "run"
    cfg = compose_cfg(*overrides(demo_files, out))
    assert config_problems(cfg, overrides=[]) == []
    entry = run_task_adaptation(cfg)["methods"][ROW]
    assert entry["reward"] == "true env reward (RL transfer baseline)"
    assert entry["target"]["env_name"] == "cartpole-continuous"
    assert entry["target"]["n_episodes"] == 2
    assert entry["source"]["env_name"] == "pendulum"
    assert entry["iterations"] == {"source": 2, "target": 3}
    assert entry["env_steps"] > 0 and entry["source_env_steps"] > 0
    assert entry["config"]["target"]["action_levels"] == 2  # the packaged yaml under TINY
    assert (out / "checkpoints" / "nfqi_tatl.pt").exists()
    md = (out / "results.md").read_text()
    assert f"| {ROW} | {100 * entry['target']['success_rate']:.1f} [100]" in md
    # the entry is recorded: a rerun trains nothing
    monkeypatch.setattr(dtail.baselines.NFQITATL, "train_target", None)
    assert run_task_adaptation(cfg)["methods"][ROW] == entry
    monkeypatch.undo()
    # interrupted after one target iteration (the checkpoint of that moment, no entry): the
    # rerun continues from the checkpoint to the uninterrupted result
    model = dtail.baselines.NFQITATL.load(out / "checkpoints" / "nfqi_tatl.pt")
    assert model.target_model.iterations == 3
    stages = json.loads((out / "stages.json").read_text())
    for key in [k for k in stages if k.startswith(("entry/", "nfqi_tatl/"))]:
        del stages[key]
    (out / "stages.json").write_text(json.dumps(stages))
    fresh = dtail.baselines.NFQITATL(
        {"name": "pendulum"},
        {"name": "cartpole-continuous"},
        config=model.config,
        seed=int(cfg.seed),
    )
    fresh.train_source(1)
    fresh.train_source(1)
    fresh.fit_mapping()
    fresh.train_target(1)
    fresh.save(out / "checkpoints" / "nfqi_tatl.pt")
    calls: list[int] = []
    real = dtail.baselines.NFQITATL.train_target
    monkeypatch.setattr(
        dtail.baselines.NFQITATL,
        "train_target",
        lambda self, n: (calls.append(n), real(self, n))[1],
    )
    resumed = run_task_adaptation(cfg)["methods"][ROW]
    assert calls == [1, 1]  # the two iterations left
    assert resumed["target"]["returns"] == entry["target"]["returns"]
    assert resumed["source"]["returns"] == entry["source"]["returns"]
    assert resumed["env_steps"] == entry["env_steps"]


def test_bad_settings_and_pairs_are_refused_before_work(demo_files, tmp_path, monkeypatch) -> None:
    base = [o for o in overrides(demo_files, tmp_path / "a") if o != TINY]
    cfg = compose_cfg(*base, "nfqi_tatl={guide_end: 2}")
    problems = config_problems(cfg, overrides=[])
    assert any("nfqi_tatl" in p and "guide_end" in p for p in problems), problems
    cfg = compose_cfg(*overrides(demo_files, tmp_path / "b"), "budget.nfqi_target_iterations=-1")
    assert any("budget.nfqi_target_iterations" in p for p in config_problems(cfg, overrides=[]))
    # a pair NFQI cannot discretize: the method's check names it, nothing runs
    import dtail.baselines.ta_tl as ta_tl

    monkeypatch.setattr(
        ta_tl, "discretization_problem", lambda space: "its Box action space has infinite bounds"
    )
    cfg = compose_cfg(*overrides(demo_files, tmp_path / "c"))
    with pytest.raises(SystemExit, match="NFQI \\+ TA-TL cannot discretize the source"):
        run_task_adaptation(cfg)
    assert not (tmp_path / "c" / "checkpoints").exists()
