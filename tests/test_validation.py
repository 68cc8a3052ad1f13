"""Issue 11, items 6, 7, 8, 11 and 12 (part D): the whole config is checked in one pass
before any expert, demonstration or training work; bad values are refused with messages
naming the key, the value and what is allowed."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

import dtail.experiments.data_efficiency
import dtail.experts.jobs
import dtail.pipeline
from dtail.cli import config_dir, run_job
from dtail.validation import ConfigProblems, config_problems, validate_config

sys.path.insert(0, str(Path(__file__).parent / "agents"))
from controllers import collect  # tests/agents/controllers.py

JOB_FUNCTIONS = {
    "dtail": (dtail.pipeline, "run_dtail_experiment"),
    "data_efficiency": (dtail.experiments.data_efficiency, "run_data_efficiency"),
    "collect": (dtail.experts.jobs, "run_collect"),
}


def compose_cfg(*overrides: str):
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides))


@pytest.fixture
def no_work(monkeypatch):
    """Every job function replaced by one that fails the test if it is ever called."""
    calls: list[str] = []

    def refuse(cfg):
        calls.append(str(cfg.job))
        raise AssertionError(f"the {cfg.job} job ran although its config is invalid")

    for module, name in JOB_FUNCTIONS.values():
        monkeypatch.setattr(module, name, refuse)
    return calls


def refused(*overrides: str, cli: bool = True) -> str:
    """The message `run_job` refuses the config with (the job never runs)."""
    cfg = compose_cfg(*overrides)
    with pytest.raises(SystemExit) as e:
        run_job(cfg, overrides=list(overrides) if cli else [])
    return str(e.value)


@pytest.fixture(scope="module")
def pendulum_demos():
    return collect("pendulum", 1, 0)


TINY = {"n_envs": 1, "n_steps": 16, "batch_size": 16, "disc_batch_size": 16, "eval_every": 0}


# -- item 6: bad values refused before the source phase --------------------------------


@pytest.mark.parametrize(
    ("override", "key", "value"),
    [
        ("schedule.lam=1.5", "schedule.lam", "1.5"),
        ("schedule.lam=-0.1", "schedule.lam", "-0.1"),
        ("schedule.lam=abc", "schedule.lam", "'abc'"),
        ("budget.adapt_timesteps=-5", "budget.adapt_timesteps", "-5"),
        ("eval.episodes=0", "eval.episodes", "0"),
    ],
)
def test_item6_bad_values_are_refused_before_any_training(no_work, override, key, value) -> None:
    message = refused("experiment=quickstart", override)
    assert key in message and f"got {value}" in message, message
    assert "nothing was run" in message
    assert no_work == []  # the job (experts, demonstrations, training) never started


# -- item 7: checkpoint_every = 0 ------------------------------------------------------


def test_item7_checkpoint_every_zero_is_refused_by_the_cli(no_work) -> None:
    message = refused("experiment=quickstart", "checkpoint_every=0")
    assert "checkpoint_every must be a positive integer" in message and "got 0" in message
    assert no_work == []


def test_item7_checkpoint_every_zero_is_refused_by_the_agents_api(pendulum_demos) -> None:
    from dtail.adaptation import make_schedule
    from dtail.agents import DTAILGAN, GAIL

    cartpole = collect("cartpole-continuous", 1, 50)
    agent = DTAILGAN("pendulum", pendulum_demos, config=TINY, seed=0, verbose=0)
    with pytest.raises(ValueError, match="checkpoint_every must be a positive int, got 0"):
        agent.train(32, checkpoint_every=0)
    with pytest.raises(ValueError, match="checkpoint_every must be a positive int, got 0"):
        agent.adapt(
            "cartpole-continuous",
            cartpole,
            schedule=make_schedule("never"),
            total_timesteps=32,
            checkpoint_every=0,
        )
    assert agent.env_steps == 0 and len(agent.tasks) == 1  # refused before any work
    agent.close()
    gail = GAIL("pendulum", pendulum_demos, config=TINY, seed=0, verbose=0)
    with pytest.raises(ValueError, match="checkpoint_every"):
        gail.train(32, checkpoint_every=0)
    with pytest.raises(ValueError, match="checkpoint_every"):
        gail.finetune("cartpole-continuous", cartpole, total_timesteps=32, checkpoint_every=-1)
    assert gail.env_steps == 0 and len(gail.tasks) == 1
    gail.close()


# -- item 8: accepted and ignored ------------------------------------------------------


def test_item8_negative_demo_count_and_fractional_budget_are_refused(no_work) -> None:
    message = refused("experiment=quickstart", "demos.n_source=-1")
    assert "demos.n_source must be a positive integer" in message and "got -1" in message
    message = refused("experiment=quickstart", "budget.source_timesteps=2000.7")
    assert "budget.source_timesteps must be a positive integer" in message
    assert "got 2000.7" in message
    # a float holding a whole number (YAML's 1e5) is a valid budget
    assert (
        config_problems(compose_cfg("experiment=quickstart", "budget.source_timesteps=2e3")) == []
    )
    assert no_work == []


def test_extend_is_refused_where_no_row_can_be_continued(no_work) -> None:
    message = refused("experiment=quickstart", "extend=true")
    assert "extend=true continues rows" in message and "'dtail'" in message
    assert "extend must be true or false" in refused("experiment=quickstart", "extend=2")
    assert config_problems(compose_cfg("experiment=tail_door_hammer", "extend=true")) == []
    assert no_work == []


def test_item8_unknown_methods_are_refused_for_every_job_with_methods(no_work) -> None:
    message = refused("experiment=quickstart", "methods=[FOO]")
    assert "methods has unknown methods ['FOO']" in message and "DTAIL-GAN" in message
    message = refused("experiment=data_efficiency", "data_efficiency.methods=[FOO]")
    assert "data_efficiency.methods has unknown methods ['FOO']" in message
    assert no_work == []


def test_item8_a_group_the_experiment_ignores_is_an_error_naming_it(no_work) -> None:
    # on the command line (the overrides name the group) ...
    message = refused("experiment=quickstart", "env=acrobot")
    assert "env=acrobot is ignored" in message and "source.name" in message
    # ... and from Python, with no overrides: the composed group differs from its default
    message = refused("experiment=quickstart", "env=acrobot", cli=False)
    assert "env.name=acrobot is ignored" in message
    message = refused("experiment=data_efficiency", "expert=sac")
    assert "expert=sac is ignored" in message and "demos.source_expert" in message
    message = refused("experiment=collect", "agent.lr=0.1")
    assert "agent.lr=0.1 is ignored" in message and "collect" in message
    # an agent row that none of the chosen methods reads (quickstart: PPO, DTAIL-GAN)
    message = refused("experiment=quickstart", "thesis_agent.lr=0.001")
    assert "thesis_agent.lr=0.001 is ignored" in message and "DTAIL-GAN (thesis)" in message
    # a group the experiment does read is fine
    overrides = ["experiment=quickstart", "agent.lr=0.002", "schedule=forgetting_curve"]
    assert config_problems(compose_cfg(*overrides), overrides=overrides) == []
    assert no_work == []


def test_a_variant_label_is_checked_where_rows_carry_it_and_refused_where_none_do(no_work) -> None:
    # the chapter-5 job and the protocols label their rows: a label with brackets is refused
    for experiment in ("quickstart", "tail_door_hammer"):
        message = refused(f"experiment={experiment}", "variant='a[b]'")
        assert "variant must be null or a short label" in message and "'a[b]'" in message
        assert config_problems(compose_cfg(f"experiment={experiment}", "variant=2M")) == []
    # data_efficiency and continual write no labelled rows: a label would be dropped
    for experiment, job in (
        ("data_efficiency", "data_efficiency"),
        ("continual_metaworld", "continual"),
    ):
        message = refused(f"experiment={experiment}", "variant=2M")
        assert f"variant=2M is ignored: the {job} job does not label its rows" in message
        assert "hydra.run.dir" in message
    assert no_work == []


# -- item 11: clear messages -----------------------------------------------------------


def test_item11_non_numeric_budget_names_the_key_not_int(no_work) -> None:
    message = refused("experiment=quickstart", "budget.source_timesteps=abc")
    assert "budget.source_timesteps must be a positive integer (env steps), got 'abc'" in message
    assert "invalid literal" not in message
    assert no_work == []


def test_item11_several_bad_values_are_reported_in_one_error(no_work) -> None:
    overrides = [
        "experiment=quickstart",
        "schedule.lam=1.5",
        "budget.adapt_timesteps=-5",
        "eval.episodes=0",
        "checkpoint_every=0",
        "demos.n_source=-1",
        "budget.source_timesteps=2000.7",
        "methods=[FOO]",
        "env=acrobot",
        "agent.embedding_hidden=[0]",
    ]
    with pytest.raises(ConfigProblems) as e:
        validate_config(compose_cfg(*overrides), overrides=overrides)
    keys = [
        "schedule.lam",
        "budget.adapt_timesteps",
        "eval.episodes",
        "checkpoint_every",
        "demos.n_source",
        "budget.source_timesteps",
        "methods",
        "env=acrobot",
        "agent.embedding_hidden",
    ]
    assert len(e.value.problems) == len(keys), e.value.problems
    for key in keys:
        assert any(p.startswith(key) for p in e.value.problems), (key, e.value.problems)
    assert isinstance(e.value, ValueError)  # the Python API raises a ValueError
    assert no_work == []


def test_item11_agent_seed_out_of_range_names_seed_and_its_range(pendulum_demos) -> None:
    from dtail.agents import DTAILGAN, GAIL

    with pytest.raises(ValueError, match=r"seed must be an int in \[0, 2\*\*32 - 1\]"):
        DTAILGAN("pendulum", pendulum_demos, config=TINY, seed=2**70, verbose=0)
    with pytest.raises(ValueError, match=r"seed must be an int in \[0, 2\*\*32 - 1\]"):
        GAIL("pendulum", pendulum_demos, config=TINY, seed=-1, verbose=0)
    # evaluations during training use the curve seeds 10_000 + seed: checked up front
    with pytest.raises(ValueError, match=r"seed must be in \[0, 9999\].*eval_every=5"):
        DTAILGAN("pendulum", pendulum_demos, config={**TINY, "eval_every": 5}, seed=20_000)
    DTAILGAN("pendulum", pendulum_demos, config=TINY, seed=2**32 - 1, verbose=0).close()


def test_item11_agent_config_values_of_the_wrong_type_name_the_field(pendulum_demos) -> None:
    from dtail.agents import DTAILGAN, GAIL
    from dtail.baselines import BC

    for cls in (DTAILGAN, GAIL, BC):
        kwargs = {} if cls is BC else {"verbose": 0}
        with pytest.raises(ValueError, match="lr must be a number, got 'abc'"):
            cls("pendulum", pendulum_demos, config={"lr": "abc"}, seed=0, **kwargs)
    message = refused("experiment=quickstart", "agent.embedding_hidden=[64,-1]")
    assert "agent.embedding_hidden must be a list of positive integers" in message


def test_item11_evaluate_checks_the_derived_episode_seeds_before_the_env(monkeypatch) -> None:
    import dtail.envs
    from dtail.eval import evaluate

    def no_env(*args, **kwargs):
        raise AssertionError("an env was built")

    monkeypatch.setattr(dtail.envs, "make_env", no_env)
    with pytest.raises(ValueError, match=r"seed=777000 .* 2\*\*32 - 1.*seed <= 429396"):
        evaluate(lambda obs: np.zeros(4), "window-open", seed=777000)
    # and the run's seed in the config, before any work
    message = refused("experiment=quickstart", "seed=777000")
    assert "seed must be an integer in [0, 9999]" in message and "got 777000" in message


# -- item 12: accepted without a word --------------------------------------------------


def test_item12_predict_refuses_nan_observations(pendulum_demos) -> None:
    from dtail.agents import DTAILGAN
    from dtail.baselines import BC

    agent = DTAILGAN("pendulum", pendulum_demos, config=TINY, seed=0, verbose=0)
    bc = BC("pendulum", pendulum_demos, seed=0)
    for model in (agent, bc):
        with pytest.raises(ValueError, match="non-finite value"):
            model.predict(np.array([1.0, math.nan, 0.0]))
        with pytest.raises(ValueError, match="non-finite value"):
            model.predict(np.array([[1.0, 0.0, 0.0], [0.0, 0.0, math.inf]]))
        action, _ = model.predict(np.array([1.0, 0.0, 0.0]))
        assert np.all(np.isfinite(action))
    agent.close()


def test_item12_physics_overrides_are_bounded_to_sensible_ranges() -> None:
    from dtail.envs.physics import normalize_physics

    with pytest.raises(ValueError, match=r"body_mass.*Object.*\(0, 10000\] kg.*1e\+300"):
        normalize_physics({"body_mass": {"Object": 1e300}})
    with pytest.raises(ValueError, match=r"geom_friction.*\[0, 100\]"):
        normalize_physics({"geom_friction": {"body:door": [4.0, 4.0, 1e6]}})
    with pytest.raises(ValueError, match=r"dof_damping.*\[0, 10000\]"):
        normalize_physics({"dof_damping": {"hinge": 1e9}})
    assert normalize_physics({"body_mass": {"Object": 1.0}}) == {"body_mass": {"Object": 1.0}}
    overrides = ["experiment=quickstart", "source.physics={body_mass: {pole: 1e300}}"]
    assert any("source.physics" in p for p in config_problems(compose_cfg(*overrides)))


def test_item12_every_hidden_size_of_every_agent_config_is_a_positive_int() -> None:
    from dataclasses import fields

    from dtail.agents import DTAILGANConfig, GAILConfig
    from dtail.agents.core import Policy
    from dtail.baselines import BCConfig

    for cls in (DTAILGANConfig, GAILConfig, BCConfig):
        hidden = [f.name for f in fields(cls) if f.name.endswith("_hidden")]
        assert hidden
        for name in hidden:
            for bad in ((0,), (64, -3), ("x",), 5):
                with pytest.raises(ValueError, match=f"{name} must be a list of positive"):
                    cls.from_dict({name: bad})
    with pytest.raises(ValueError, match="embedding_hidden must be a list of positive"):
        Policy(
            n_obs=3,
            n_act=1,
            embedding_dim=4,
            embedding_hidden=(0,),
            generator_hidden=(4,),
            critic_hidden=(4,),
            activation="tanh",
            log_std_init=0.0,
            task_heads=False,
            discrete=False,
        )


# -- the shipped configs stay valid ----------------------------------------------------


def test_every_shipped_experiment_passes_validation() -> None:
    names = sorted(p.stem for p in (config_dir() / "experiment").glob("*.yaml"))
    for name in names:
        problems = config_problems(compose_cfg(f"experiment={name}"), overrides=[])
        assert problems == [], (name, problems)
    assert config_problems(compose_cfg(), overrides=[]) == []  # the info job
