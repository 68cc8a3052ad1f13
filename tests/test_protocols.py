"""The chapter-3/4 experiment protocols (`dtail.experiments.protocols`): every shipped config
composes and validates; tiny runs of domain and task adaptation write result.json and
results.md with Table 3.3 / 4.3 and resume from their stages; bad input is refused before
any work; the registry, the tables and the aggregation over seeds."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

import dtail.baselines
import dtail.experiments.protocols as protocols
from dtail.cli import JOBS, config_dir, run_job
from dtail.data import save_demos
from dtail.eval import write_result
from dtail.eval.aggregate import main as aggregate_main
from dtail.eval.aggregate import protocol_rows, protocol_tables
from dtail.eval.tables import ORACLE_SUFFIX, table_3_3, table_4_3
from dtail.experiments.protocols import (
    DOMAIN_ADAPTATION,
    TASK_ADAPTATION,
    methods,
    protocol_problems,
    run_domain_adaptation,
    run_task_adaptation,
)
from dtail.experiments.protocols.common import entry_label
from dtail.experiments.protocols.domain import run_domain_adaptation as domain_job
from dtail.validation import config_problems

sys.path.insert(0, str(Path(__file__).parent / "agents"))
from controllers import collect  # tests/agents/controllers.py

DOMAIN_CONFIGS = ("dail_pendulum_acrobot", "dail_pendulum_cartpole", "dail_acrobot_cartpole")
TASK_CONFIGS = ("tail_pendulum_cartpole", "tail_windowopen_windowclose", "tail_door_hammer")

TINY_DAIL = [
    f"++{node}.{key}"
    for node in ("dail_agent", "dail_thesis_agent")
    for key in ("n_envs=2", "n_steps=32", "batch_size=32", "disc_batch_size=32", "eval_every=0")
]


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


def domain_overrides(demo_files, out: Path, *extra: str) -> list[str]:
    """Pendulum → CartPole (Discrete) with controller demonstrations, tiny budgets."""
    return [
        "experiment=dail_pendulum_cartpole",
        "demos.expert.kind=file",
        f"+demos.expert.path={demo_files['pendulum']}",
        "demos.n=2",
        "budget.dail_timesteps=64",
        "budget.trpo_timesteps=1024",
        "eval.episodes=2",
        f"output_dir={out}",
        *TINY_DAIL,
        *extra,
    ]


def task_overrides(demo_files, out: Path, *extra: str) -> list[str]:
    """Pendulum → CartPole (continuous) with controller demonstrations, tiny budgets."""
    return [
        "experiment=tail_pendulum_cartpole",
        "demos.source_expert.kind=file",
        f"+demos.source_expert.path={demo_files['pendulum']}",
        "demos.target_expert.kind=file",
        f"+demos.target_expert.path={demo_files['cartpole-continuous']}",
        "demos.n_source=2",
        "demos.n_target=2",
        "budget.ppo_source_timesteps=64",
        "budget.ppo_target_timesteps=64",
        "ppo_finetune={n_steps: 8, batch_size: 32, n_epochs: 1}",
        "bc.epochs=2",
        "eval.episodes=2",
        f"output_dir={out}",
        *extra,
    ]


# -- configs ----------------------------------------------------------------------------


@pytest.mark.parametrize("name", DOMAIN_CONFIGS + TASK_CONFIGS)
def test_every_protocol_config_composes_and_validates(name) -> None:
    cfg = compose_cfg(f"experiment={name}")
    assert cfg.job in JOBS and cfg.experiment_name == name
    assert config_problems(cfg, overrides=[]) == []
    protocol = DOMAIN_ADAPTATION if name.startswith("dail_") else TASK_ADAPTATION
    assert cfg.job == protocol
    assert set(cfg.methods) <= set(methods(protocol))
    assert int(cfg.eval.episodes) == 100
    if protocol == DOMAIN_ADAPTATION:
        assert int(cfg.demos.n) == 20 and "TRPO" in cfg.methods
    else:
        assert (int(cfg.demos.n_source), int(cfg.demos.n_target)) == (30, 15)


def test_the_registry_lists_each_protocols_rows_in_table_order() -> None:
    assert list(methods(DOMAIN_ADAPTATION)) == [
        "DAIL-GAN",
        "DAIL-GAN (thesis)",
        "DAIL-GAN (untrained D)",
        "DAIL-GAN (ending only)",
        "GAMA-PA",
        "GAIL",
        "BC",
        "TRPO",
    ]
    assert list(methods(TASK_ADAPTATION)) == [
        "TAIL-GAN",
        "TAIL-GAN (literal)",
        "TAIL-GAN (untrained D)",
        "TAIL-GAN (ending only)",
        "PPO + fine-tuning",
        "BC",
        "NFQI + TA-TL",
    ]
    assert methods(DOMAIN_ADAPTATION)["TRPO"].unavailable() is None
    missing = protocols.Method(
        name="X", protocol=TASK_ADAPTATION, run=lambda run: {}, requires="dtail.agents:NOPE"
    )
    assert "not available in this installation yet" in (missing.unavailable() or "")
    with pytest.raises(SystemExit, match="X is not available in this installation yet"):
        missing.require()


# -- bad input, refused before any work ---------------------------------------------------


@pytest.fixture
def no_work(monkeypatch):
    """The protocol jobs replaced by functions that fail the test when called."""

    def refuse(cfg):
        raise AssertionError(f"the {cfg.job} job ran although its config is invalid")

    monkeypatch.setattr(protocols, "run_domain_adaptation", refuse)
    monkeypatch.setattr(protocols, "run_task_adaptation", refuse)


def refused(*overrides: str) -> str:
    with pytest.raises(SystemExit) as e:
        run_job(compose_cfg(*overrides), overrides=list(overrides))
    return str(e.value)


def test_the_same_domain_twice_is_refused(no_work, tmp_path) -> None:
    message = refused("experiment=dail_pendulum_acrobot", "learner_domain.name=pendulum")
    assert "expert_domain and learner_domain are the same task and physics (pendulum" in message
    # the Python entry point refuses it too, before the run folder exists
    cfg = compose_cfg(
        "experiment=dail_pendulum_acrobot",
        "learner_domain.name=pendulum",
        f"output_dir={tmp_path / 'run'}",
    )
    with pytest.raises(SystemExit, match="same task and physics"):
        domain_job(cfg)
    assert not (tmp_path / "run").exists()


def test_a_variant_is_the_same_domain_as_its_physics_spelled_out(no_work) -> None:
    # door-friction4 is door with the door panel's friction [4, 4, 4]: a domain-adaptation
    # run between the two is no domain shift at all
    cfg = compose_cfg(
        "experiment=dail_pendulum_acrobot",
        "expert_domain.name=door-friction4",
        "learner_domain.name=door",
        'methods=["TRPO"]',
    )
    cfg.learner_domain.physics = {"geom_friction": {"body:door": [4, 4, 4]}}
    assert any("same task and physics (door" in p for p in protocol_problems(cfg))
    other = compose_cfg(
        "experiment=dail_pendulum_acrobot",
        "expert_domain.name=door",
        "learner_domain.name=door-friction4",
        'methods=["BC","GAIL","TRPO"]',
    )
    assert protocol_problems(other) == []  # same spaces: BC and GAIL can run there


def test_physics_on_a_task_without_mujoco_is_refused(no_work) -> None:
    cfg = compose_cfg("experiment=dail_pendulum_cartpole")
    cfg.learner_domain.physics = {"body_mass": {"pole": 2.0}}
    problems = config_problems(cfg, overrides=[])
    assert any(
        p.startswith("learner_domain.physics=") and "MuJoCo tasks only" in p for p in problems
    ), problems


def test_bc_and_gail_across_different_spaces_are_refused(no_work) -> None:
    message = refused("experiment=dail_pendulum_acrobot", 'methods=["BC","GAIL","TRPO"]')
    for method in ("BC", "GAIL"):
        assert f"{method} cannot run in domain adaptation pendulum → acrobot" in message
    assert "acrobot: obs Box(6,), act Discrete(3)" in message
    assert "TRPO cannot" not in message


def test_negative_lambda_and_unknown_methods_are_refused(no_work) -> None:
    message = refused("experiment=dail_pendulum_cartpole", "++dail_agent.lam=-0.5")
    assert "dail_agent.lam must be >= 0" in message and "-0.5" in message
    message = refused("experiment=tail_pendulum_cartpole", "++tail_agent.lam=-1")
    assert "tail_agent.lam must be" in message and ">= 0" in message and "-1" in message
    message = refused("experiment=tail_pendulum_cartpole", 'methods=["TRPO"]')
    assert "'TRPO' is not a task_adaptation method" in message


def test_ppo_finetune_on_discrete_actions_and_ignored_groups_are_refused(no_work) -> None:
    message = refused("experiment=tail_pendulum_cartpole", "target.name=cartpole")
    assert "PPO + fine-tuning cannot run on cartpole" in message
    message = refused("experiment=dail_pendulum_cartpole", "agent.lr=0.5")
    assert "agent.lr=0.5 is ignored" in message and "dail_agent" in message


def test_a_method_whose_agent_is_missing_is_refused(no_work, monkeypatch) -> None:
    import dtail.agents

    monkeypatch.delattr(dtail.agents, "DAILGAN")
    message = refused("experiment=dail_pendulum_cartpole")
    assert "DAIL-GAN is not available in this installation yet" in message
    assert "DAIL-GAN (thesis) is not available" in message
    # only when it is asked for
    cfg = compose_cfg("experiment=dail_pendulum_cartpole", 'methods=["TRPO"]')
    assert config_problems(cfg, overrides=[]) == []


# -- tiny runs ----------------------------------------------------------------------------


def test_domain_adaptation_runs_writes_table_3_3_and_resumes(
    demo_files, tmp_path, monkeypatch
) -> None:
    out = tmp_path / "run"
    rows = ["DAIL-GAN", "DAIL-GAN (thesis)", "DAIL-GAN (untrained D)", "DAIL-GAN (ending only)"]
    methods_override = "methods=[" + ",".join(f"'{m}'" for m in [*rows, "TRPO"]) + "]"
    cfg = compose_cfg(*domain_overrides(demo_files, out, methods_override))  # GAMA-PA: its own
    assert config_problems(cfg, overrides=[]) == []
    result = run_domain_adaptation(cfg)
    for name in (
        "result.json",
        "results.md",
        "stages.json",
        "checkpoints/trpo.zip",
        "checkpoints/dail.pt",
        "episode_dail.png",  # the thesis's Figs. 3.4-3.6
        "episode_dail_thesis.png",
    ):
        assert (out / name).exists(), name
    saved = json.loads((out / "result.json").read_text())
    entries = saved["metrics"]["methods"]
    assert list(entries) == [*rows, "TRPO"]
    assert entries["DAIL-GAN (untrained D)"]["config"]["disc_updates"] == 0
    assert entries["DAIL-GAN"]["config"]["disc_updates"] > 0
    assert entries["DAIL-GAN"]["config"]["absorbing"] is True  # ours; the thesis's: no
    assert entries["DAIL-GAN (thesis)"]["config"]["absorbing"] is False
    assert entries["DAIL-GAN (ending only)"]["config"]["train_networks"] is False
    for entry in entries.values():
        learner = entry["learner"]
        assert learner["env_name"] == "cartpole" and learner["n_episodes"] == 2
        assert len(learner["returns"]) == 2
    assert entries["TRPO"]["env_steps"] >= 1024
    assert entries["DAIL-GAN"]["env_steps"] >= 64
    assert saved["metrics"]["protocol"] == DOMAIN_ADAPTATION
    assert saved["metrics"]["demos"]["n"] == 2
    md = (out / "results.md").read_text()
    assert "Table 3.3" in md and "Pendulum→CartPole" in md and "[289.74 ± 171.21]" in md
    trpo = entries["TRPO"]["learner"]
    assert f"{trpo['mean_return']:.1f} ± {trpo['std_return']:.1f} [497.13 ± 28.56]" in md
    # a rerun in the same folder trains nothing: every row is a finished stage
    stages = json.loads((out / "stages.json").read_text())

    def no_training(*args, **kwargs):
        raise AssertionError("a finished row was trained again")

    monkeypatch.setattr(dtail.baselines, "train_rl", no_training)
    again = run_domain_adaptation(cfg)
    assert json.loads((out / "stages.json").read_text()) == stages
    assert again["methods"] == result["methods"]
    # a row interrupted after its training resumes from its checkpoint and stages
    del stages["entry/TRPO"], stages["trpo/learner"]
    (out / "stages.json").write_text(json.dumps(stages))
    resumed = run_domain_adaptation(cfg)["methods"]["TRPO"]
    for key in ("returns", "successes", "seeds"):
        assert resumed["learner"][key] == result["methods"]["TRPO"]["learner"][key]
    assert resumed["env_steps"] == result["methods"]["TRPO"]["env_steps"]
    # other settings in the same folder are refused, naming the key
    with pytest.raises(SystemExit, match=r"budget\.trpo_timesteps"):
        run_domain_adaptation(
            compose_cfg(*domain_overrides(demo_files, out), "budget.trpo_timesteps=2048")
        )


def test_extend_continues_the_dail_gan_and_gail_rows(demo_files, tmp_path, capsys) -> None:
    from dtail.experiments.protocols.registry import extendable_stages

    names = extendable_stages(DOMAIN_ADAPTATION)
    assert names["budget.dail_timesteps"][:2] == ["entry/DAIL-GAN", "dail/"]
    assert names["budget.gail_timesteps"] == ["entry/GAIL", "gail/"]
    assert "budget.trpo_timesteps" not in names  # TRPO's SB3 model is not continued
    folder = tmp_path / "run"
    extra = ('methods=["DAIL-GAN"]',)
    run_domain_adaptation(compose_cfg(*domain_overrides(demo_files, folder, *extra)))
    recorded = json.loads((folder / "stages.json").read_text())
    covered = [k for k in recorded if k.startswith(("entry/DAIL-GAN", "dail/"))]
    assert sorted(covered) == ["dail/learner", "entry/DAIL-GAN"]
    capsys.readouterr()
    longer = compose_cfg(
        *domain_overrides(demo_files, folder, *extra, "budget.dail_timesteps=128", "extend=true")
    )
    result = run_domain_adaptation(longer)
    assert "budget.dail_timesteps: 64 → 128" in capsys.readouterr().err
    assert result["methods"]["DAIL-GAN"]["env_steps"] == 128


def test_extend_names_the_settings_whose_schedule_depends_on_the_budget() -> None:
    from dtail.experiments.protocols.common import budget_dependent_settings

    base = ("experiment=tail_windowopen_windowclose",)
    assert (
        budget_dependent_settings(compose_cfg(*base, "methods=[TAIL-GAN]"), TASK_ADAPTATION) == []
    )
    # Door → Hammer's preset decays its step sizes: a continued row says so
    assert budget_dependent_settings(
        compose_cfg("experiment=tail_door_hammer", "methods=[TAIL-GAN]"), TASK_ADAPTATION
    ) == ["tail_agent.lr_schedule: linear"]
    cfg = compose_cfg(
        *base,
        "methods=[TAIL-GAN,BC]",
        "tail_agent.lr_schedule=linear",
        "tail_agent.reward_freeze_at=0.5",
        "tail_agent.trpo_bc_schedule=linear",  # with no demonstration term: harmless
    )
    assert budget_dependent_settings(cfg, TASK_ADAPTATION) == [
        "tail_agent.lr_schedule: linear",
        "tail_agent.reward_freeze_at: 0.5",
    ]
    assert (
        budget_dependent_settings(
            compose_cfg(*base, "methods=[BC]", "tail_agent.lr_schedule=linear"), TASK_ADAPTATION
        )
        == []
    )


def test_an_interrupted_dail_gan_row_resumes_to_the_uninterrupted_result(
    demo_files, tmp_path, monkeypatch
) -> None:
    import torch

    from dtail.agents import DAILGAN

    extra = ('methods=["DAIL-GAN"]', "budget.dail_timesteps=192", "checkpoint_every=1")
    straight = run_domain_adaptation(
        compose_cfg(*domain_overrides(demo_files, tmp_path / "straight", *extra))
    )
    original = DAILGAN.train

    def interrupted(self, total_timesteps, **kwargs):
        original(self, 64, **kwargs)  # one iteration of 2 envs x 32 steps, checkpointed
        raise RuntimeError("interrupted")

    monkeypatch.setattr(DAILGAN, "train", interrupted)
    cfg = compose_cfg(*domain_overrides(demo_files, tmp_path / "killed", *extra))
    with pytest.raises(RuntimeError, match="interrupted"):
        run_domain_adaptation(cfg)
    assert not (tmp_path / "killed" / "result.json").exists()
    assert (
        DAILGAN.load(tmp_path / "killed" / "checkpoints" / "dail.pt")
        .counters.phases["train"]
        .env_steps
        == 64
    )
    monkeypatch.setattr(DAILGAN, "train", original)
    resumed = run_domain_adaptation(cfg)
    a, b = straight["methods"]["DAIL-GAN"], resumed["methods"]["DAIL-GAN"]
    assert a["env_steps"] == b["env_steps"] == 192
    for key in ("returns", "successes", "lengths"):
        assert a["learner"][key] == b["learner"][key]
    params = [
        DAILGAN.load(tmp_path / name / "checkpoints" / "dail.pt").policy.state_dict()
        for name in ("straight", "killed")
    ]
    assert params[0].keys() == params[1].keys()
    for name, value in params[0].items():
        assert torch.equal(value, params[1][name]), name


TINY_TAIL = [
    f"++{node}.{key}"
    for node in ("tail_agent", "tail_literal_agent")
    for key in ("n_envs=2", "n_steps=32", "batch_size=32", "disc_batch_size=32", "eval_every=0")
]


def test_extend_continues_finished_rows_to_what_the_larger_budget_makes(
    demo_files, tmp_path, monkeypatch, capsys
) -> None:
    """extend=true in a finished folder: the TAIL-GAN row continues from its checkpoint to
    the very row a run with the larger budget makes from the start; BC is left as it was."""
    import torch

    from dtail.agents import TAILGAN
    from dtail.baselines import BC

    rows = ['methods=["TAIL-GAN","BC"]', *TINY_TAIL, "checkpoint_every=1"]
    folder = tmp_path / "extended"
    short = run_task_adaptation(
        compose_cfg(*task_overrides(demo_files, folder, *rows, "budget.tail_timesteps=64"))
    )
    assert short["methods"]["TAIL-GAN"]["env_steps"] == 64
    longer = (*rows, "budget.tail_timesteps=192", "variant=192")
    fresh = run_task_adaptation(
        compose_cfg(*task_overrides(demo_files, tmp_path / "fresh", *longer))
    )
    bc_trained: list = []
    monkeypatch.setattr(BC, "train", lambda self, *a, **k: bc_trained.append(1) or self)
    capsys.readouterr()
    extended = run_task_adaptation(
        compose_cfg(*task_overrides(demo_files, folder, *longer, "extend=true"))
    )
    assert "budget.tail_timesteps: 64 → 192" in capsys.readouterr().err
    a, b = fresh["methods"]["TAIL-GAN [192]"], extended["methods"]["TAIL-GAN [192]"]
    assert a["env_steps"] == b["env_steps"] == 192
    for key in ("returns", "successes", "lengths"):
        assert a["target"][key] == b["target"][key]
    params = [
        TAILGAN.load(tmp_path / name / "checkpoints" / "tail.pt").policy.state_dict()
        for name in ("fresh", "extended")
    ]
    for name, value in params[0].items():
        assert torch.equal(value, params[1][name]), name
    assert not bc_trained  # BC's budget did not change: its recorded entry is kept
    assert extended["methods"]["BC [192]"]["target"] == short["methods"]["BC"]["target"]
    # growing a budget without extend=true, or changing anything else with it, is refused
    for extra, named in (
        (("budget.tail_timesteps=256",), "budget.tail_timesteps"),
        (("budget.tail_timesteps=256", "extend=true", "bc.epochs=3"), "bc.epochs"),
    ):
        with pytest.raises(SystemExit, match=named):
            run_task_adaptation(
                compose_cfg(*task_overrides(demo_files, folder, *rows, "variant=192", *extra))
            )


def test_the_tail_gan_rows_run_and_resume(demo_files, tmp_path, monkeypatch) -> None:
    from dtail.agents import TAILGAN

    out = tmp_path / "run"
    rows = '["TAIL-GAN","TAIL-GAN (literal)","TAIL-GAN (untrained D)"]'
    overrides = task_overrides(
        demo_files, out, f"methods={rows}", "budget.tail_timesteps=64", *TINY_TAIL
    )
    cfg = compose_cfg(*overrides)
    assert config_problems(cfg, overrides=[]) == []
    bad = compose_cfg(*overrides, "tail_agent.lam=-2")
    assert any("tail_agent.lam" in p for p in config_problems(bad, overrides=[]))
    predicted: list = []
    original_predict = TAILGAN.predict

    def recording_predict(self, observation, **kwargs):
        predicted.append(kwargs.get("task"))
        return original_predict(self, observation, **kwargs)

    monkeypatch.setattr(TAILGAN, "predict", recording_predict)
    result = run_task_adaptation(cfg)
    entries = result["methods"]
    assert list(entries) == ["TAIL-GAN", "TAIL-GAN (literal)", "TAIL-GAN (untrained D)"]
    assert set(predicted) == {1}  # evaluated in the target, the agent's task 1
    for entry in entries.values():
        assert entry["target"]["env_name"] == "cartpole-continuous"
        assert entry["env_steps"] >= 64
    assert entries["TAIL-GAN"]["config"]["target_weight"] > 0
    assert entries["TAIL-GAN (literal)"]["config"]["target_weight"] == 0
    assert entries["TAIL-GAN (untrained D)"]["config"]["disc_updates"] == 0
    for name in ("tail.pt", "tail_literal.pt", "tail_control.pt"):
        assert (out / "checkpoints" / name).exists()
    md = (out / "results.md").read_text()
    assert "| TAIL-GAN (literal) |" in md and "— [85]" in md
    # a row whose entry was not recorded is continued from its checkpoint, not rebuilt
    stages = json.loads((out / "stages.json").read_text())
    del stages["entry/TAIL-GAN"], stages["tail/target"]
    (out / "stages.json").write_text(json.dumps(stages))

    loaded: list = []
    original_load = TAILGAN.load.__func__

    def recording_load(cls, path, **kwargs):
        loaded.append(Path(path).name)
        return original_load(cls, path, **kwargs)

    monkeypatch.setattr(TAILGAN, "load", classmethod(recording_load))
    again = run_task_adaptation(cfg)["methods"]["TAIL-GAN"]
    assert loaded == ["tail.pt"]  # continued from its checkpoint
    assert again["target"]["returns"] == entries["TAIL-GAN"]["target"]["returns"]
    assert again["env_steps"] == entries["TAIL-GAN"]["env_steps"]


def test_task_adaptation_runs_writes_table_4_3_and_resumes(
    demo_files, tmp_path, monkeypatch
) -> None:
    out = tmp_path / "run"
    cfg = compose_cfg(*task_overrides(demo_files, out, 'methods=["PPO + fine-tuning","BC"]'))
    assert config_problems(cfg, overrides=[]) == []
    result = run_task_adaptation(cfg)
    for name in (
        "result.json",
        "results.md",
        "checkpoints/ppo_finetune_source.zip",
        "checkpoints/ppo_finetune_target.zip",
        "checkpoints/bc_target.pt",
    ):
        assert (out / name).exists(), name
    saved = json.loads((out / "result.json").read_text())
    entries = saved["metrics"]["methods"]
    assert list(entries) == ["PPO + fine-tuning", "BC"]
    for entry in entries.values():
        assert entry["target"]["env_name"] == "cartpole-continuous"
        assert entry["target"]["n_episodes"] == 2
    assert entries["PPO + fine-tuning"]["source_env_steps"] >= 64
    assert saved["metrics"]["demos"]["source"]["n"] == 2
    md = (out / "results.md").read_text()
    assert "Table 4.3" in md and "Target-task success" in md and "[100]" in md
    bc = entries["BC"]["target"]
    assert f"| BC | {100 * bc['success_rate']:.1f} | — | — |" in md
    # rerun: nothing is trained again
    stages = json.loads((out / "stages.json").read_text())
    monkeypatch.setattr(dtail.baselines.PPOFineTune, "train_source", None)
    monkeypatch.setattr(dtail.baselines.BC, "train", None)
    again = run_task_adaptation(cfg)
    assert again["methods"] == result["methods"]
    assert json.loads((out / "stages.json").read_text()) == stages
    # a row whose entry was not recorded resumes from its checkpoints
    del stages["entry/PPO + fine-tuning"]
    (out / "stages.json").write_text(json.dumps(stages))
    resumed = run_task_adaptation(cfg)
    assert resumed["methods"]["PPO + fine-tuning"] == result["methods"]["PPO + fine-tuning"]


@pytest.mark.parametrize("name", ["dail_pendulum_acrobot", "dail_acrobot_cartpole"])
def test_the_other_domain_configs_run_tiny(name, demo_files, tmp_path) -> None:
    from acrobot_controller import collect_acrobot

    expert = (
        demo_files["pendulum"]
        if name.startswith("dail_pendulum")
        else save_demos(collect_acrobot(2, 0), tmp_path / "acrobot.npz")
    )
    overrides = domain_overrides(demo_files, tmp_path / "run", 'methods=["DAIL-GAN"]')
    overrides = [o for o in overrides if not o.startswith(("experiment=", "+demos.expert.path"))]
    cfg = compose_cfg(f"experiment={name}", f"+demos.expert.path={expert}", *overrides)
    assert config_problems(cfg, overrides=[]) == []
    result = run_domain_adaptation(cfg)
    learner = result["methods"]["DAIL-GAN"]["learner"]
    assert learner["env_name"] == str(cfg.learner_domain.name) and learner["n_episodes"] == 2
    md = (tmp_path / "run" / "results.md").read_text()
    column = {
        "dail_pendulum_acrobot": "Pendulum→Acrobot",
        "dail_acrobot_cartpole": "Acrobot→CartPole",
    }
    assert column[name] in md and f"{learner['mean_return']:.1f}" in md


def test_only_acrobot_holds_its_endings() -> None:
    """Acrobot's episodes end at the goal: its experiment values an ending as held
    (`absorbing_value: hold`, λ 0.1); the CartPole pairs (episodes end by failing) and
    Table 3.4's keep the preset's DAC counts and λ 1 from the shared protocol config; the
    thesis preset is the thesis's everywhere."""
    for name in (*DOMAIN_CONFIGS, "dail_door_friction4", "dail_hammer_mass1"):
        cfg = compose_cfg(f"experiment={name}")
        ours, thesis = cfg.dail_agent, cfg.dail_thesis_agent
        acrobot = name == "dail_pendulum_acrobot"
        assert (ours.absorbing_value, ours.lam) == (("hold", 0.1) if acrobot else ("counts", 1.0))
        assert ours.absorbing and not thesis.absorbing and thesis.lam == 1.0


def test_tail_windowopen_windowclose_runs_tiny(tmp_path) -> None:
    # Meta-World's scripted experts collect one demonstration of each task (cached in
    # tmp_path); BC on the target one, evaluated on one episode
    cfg = compose_cfg(
        "experiment=tail_windowopen_windowclose",
        'methods=["BC"]',
        "demos.n_source=1",
        "demos.n_target=1",
        f"demos.cache_dir={tmp_path / 'cache'}",
        "bc.epochs=1",
        "eval.episodes=1",
        f"output_dir={tmp_path / 'run'}",
    )
    assert config_problems(cfg, overrides=[]) == []
    result = run_task_adaptation(cfg)
    assert result["methods"]["BC"]["target"]["env_name"] == "window-close"
    assert result["demos"]["source"]["kind"] == "scripted"
    assert "WindowOpen→WindowClose" in (tmp_path / "run" / "results.md").read_text()


# -- tables and aggregation ---------------------------------------------------------------


def test_tables_show_ours_with_the_thesis_in_brackets() -> None:
    md = table_3_3(
        [
            {"experiment": "dail_pendulum_acrobot", "method": "DAIL-GAN", "return": (-70, 5)},
            {"experiment": "dail_acrobot_cartpole", "method": "TRPO", "return": (500, 0)},
        ]
    )
    assert "| DAIL-GAN | -70.0 ± 5.0 [-83.31 ± 32.61] | — [289.74 ± 171.21] |" in md
    assert "| GAMA-PA | — [-386.31 ± 49.2] |" in md  # the thesis's row, not measured here
    assert "| TRPO | — [-63.18 ± 7.05] | — [497.13 ± 28.56] | 500.0 ± 0.0 [497.13 ± 28.56] |" in md
    assert "BC" not in md.split("Ours:")[0]  # rows without any figure are left out
    md = table_4_3(
        [{"experiment": "tail_pendulum_cartpole", "method": "BC", "success": 100, "return": 500}]
    )
    assert "| TAIL-GAN | — [100] | — [85] | — [80] |" in md
    assert "| BC | 100.0 | — | — |" in md and "| NFQI + TA-TL | — [500] |" in md
    # the points of a sweep (config key `variant`) are rows of their own, after their method
    md = table_3_3(
        [
            {"experiment": "dail_pendulum_cartpole", "method": m, "return": (r, 1)}
            for m, r in (("DAIL-GAN [lam=10]", 300), ("DAIL-GAN [lam=0.1]", 100), ("TRPO", 500))
        ]
    )
    lines = [line.split(" |")[0] for line in md.splitlines() if line.startswith("| ")]
    assert lines[1:5] == ["| DAIL-GAN", "| DAIL-GAN [lam=0.1]", "| DAIL-GAN [lam=10]", "| GAMA-PA"]
    assert "| DAIL-GAN [lam=10] | — [-83.31 ± 32.61] | 300.0 ± 1.0 [289.74 ± 171.21] |" in md
    assert entry_label("DAIL-GAN", {"selection": "oracle"}, "lam=1") == (
        "DAIL-GAN [lam=1]" + ORACLE_SUFFIX
    )
    with pytest.raises(ValueError, match="expected one of"):
        table_3_3([{"experiment": "dail_pendulum_acrobot", "method": "PPO", "return": 1}])
    # a pair the thesis does not have is a column of its own, after the thesis's
    md = table_3_3([{"experiment": "my_pair", "method": "TRPO", "return": (1, 0)}])
    assert "| Method | Pendulum→Acrobot | Pendulum→CartPole | Acrobot→CartPole | my_pair |" in md
    assert (
        "| TRPO | — [-63.18 ± 7.05] | — [497.13 ± 28.56] | — [497.13 ± 28.56] | 1.0 ± 0.0 |" in md
    )
    with pytest.raises(ValueError, match="two rows"):
        table_4_3([{"experiment": "tail_pendulum_cartpole", "method": "BC"}] * 2)


def _fake_result(
    folder: Path, seed: int, returns: list[float], success: float, variant: str | None = None
) -> None:
    evaluation = {
        "env_name": "cartpole",
        "n_episodes": len(returns),
        "success_rate": success,
        "mean_return": sum(returns) / len(returns),
        "std_return": 0.0,
        "returns": returns,
        "successes": [True] * len(returns),
        "lengths": [500] * len(returns),
        "seeds": list(range(len(returns))),
        "wall_time_s": 1.0,
    }
    label = f"TRPO [{variant}]" if variant else "TRPO"
    write_result(
        folder / f"{seed}{variant or ''}" / "result.json",
        experiment=f"dail_pendulum_cartpole [{variant}]" if variant else "dail_pendulum_cartpole",
        config={"experiment_name": "dail_pendulum_cartpole", "variant": variant},
        seeds=seed,
        metrics={
            "protocol": DOMAIN_ADAPTATION,
            "variant": variant,
            "methods": {label: {"learner": evaluation, "wall_time_s": 1.0, "env_steps": 9}},
        },
        wall_time_s=1.0,
        env_steps=9,
    )


def test_aggregate_pools_the_episodes_of_every_seed(tmp_path, capsys) -> None:
    _fake_result(tmp_path, 0, [100.0, 300.0], 0.5)
    _fake_result(tmp_path, 1, [500.0, 500.0], 1.0)
    _fake_result(tmp_path, 0, [7.0], 0.0, variant="budget=1")
    row, variant = protocol_rows(tmp_path)[DOMAIN_ADAPTATION]
    assert variant["method"] == "TRPO [budget=1]" and variant["return"] == (7.0, 0.0)
    assert row["seeds"] == [0, 1] and row["episodes"] == 4
    assert row["return"] == pytest.approx((350.0, 165.83123951777))  # std over 4 episodes
    assert row["success"] == pytest.approx((75.0, 35.3553390593))  # over the 2 seeds
    assert "350.0 ± 165.8 [497.13 ± 28.56]" in protocol_tables(tmp_path)
    assert aggregate_main([str(tmp_path)]) == 0
    assert "Tables 3.3 / 4.3" in capsys.readouterr().out


def test_the_agent_presets_are_composed_where_the_installation_has_them(tmp_path) -> None:
    import shutil

    folder = shutil.copytree(config_dir(), tmp_path / "configs")
    for name in ("dail_gan", "dail_gan_thesis", "tail_gan", "tail_gan_literal"):
        (folder / "agent" / f"{name}.yaml").unlink(missing_ok=True)
    with initialize_config_dir(config_dir=str(folder), version_base="1.3"):
        bare = compose(config_name="config", overrides=["experiment=dail_pendulum_cartpole"])
        acrobot = compose(config_name="config", overrides=["experiment=dail_pendulum_acrobot"])
    # only what the experiment itself sets: nothing on CartPole, hold and λ on Acrobot
    assert bare.dail_agent == {} and bare.dail_thesis_agent == {}
    assert acrobot.dail_agent == {"absorbing_value": "hold", "lam": 0.1}
    (folder / "agent" / "dail_gan_thesis.yaml").write_text("lam: 0.5\nlr: 1.0e-4\n")
    (folder / "agent" / "tail_gan_literal.yaml").write_text("lam: 2.0\n")
    with initialize_config_dir(config_dir=str(folder), version_base="1.3"):
        dail = compose(config_name="config", overrides=["experiment=dail_acrobot_cartpole"])
        tail = compose(config_name="config", overrides=["experiment=tail_door_hammer"])
    assert dail.dail_thesis_agent == {"lam": 0.5, "lr": 1.0e-4}
    assert tail.tail_literal_agent == {"lam": 2.0}


@pytest.mark.slow
def test_the_trpo_upper_bound_reaches_cartpole_with_its_tuned_budget(demo_files, tmp_path) -> None:
    # Table 3.3's TRPO row (Pendulum → CartPole) with the tuned budget (100k steps): the
    # upper bound the DAIL-GAN goal (≥ 450) is measured against
    overrides = domain_overrides(
        demo_files, tmp_path / "run", 'methods=["TRPO"]', "eval.episodes=20"
    )
    cfg = compose_cfg(*(o for o in overrides if not o.startswith("budget.trpo_timesteps")))
    assert cfg.budget.trpo_timesteps is None
    learner = run_domain_adaptation(cfg)["methods"]["TRPO"]["learner"]
    assert learner["mean_return"] >= 450, learner["mean_return"]
