"""The scripted Adroit door controller, the collect job with it, and the shift variants."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

import dtail.cli
from dtail.envs import make_env
from dtail.experts import AdroitDoorExpert, adroit_expert, adroit_settings, collect_demos
from dtail.experts.jobs import run_collect


def test_actions_are_valid_and_the_env_is_only_read() -> None:
    expert = adroit_expert("door")
    env = make_env("door", seed=0)
    obs, _ = env.reset(seed=3)
    with pytest.raises(RuntimeError, match="attach"):
        expert.predict(obs)
    expert.attach(env)
    data = env.unwrapped.data
    phases = set()
    for _ in range(60):
        qpos, qvel = data.qpos.copy(), data.qvel.copy()
        action, state = expert.predict(obs)
        np.testing.assert_array_equal(data.qpos, qpos)  # predict does not step the env
        np.testing.assert_array_equal(data.qvel, qvel)
        assert state is None and action.dtype == np.float32 and action.shape == (28,)
        assert env.action_space.contains(action)
        phases.add(expert.phase)
        obs, *_ = env.step(action)
    assert "reach" in phases and len(phases) >= 2  # it moved on from reaching


def test_deterministic() -> None:
    def actions() -> np.ndarray:
        env = make_env("door", seed=0)
        obs, _ = env.reset(seed=5)
        expert = adroit_expert("door")
        expert.attach(env)
        out = []
        for _ in range(20):
            a, _ = expert.predict(obs)
            out.append(a)
            obs, *_ = env.step(a)
        return np.array(out)

    np.testing.assert_array_equal(actions(), actions())


def test_settings_and_errors() -> None:
    tuned = adroit_settings("door")  # read from tuned/adroit.yaml
    assert tuned and all(adroit_expert("door").params[k] == v for k, v in tuned.items())
    assert adroit_settings("door-friction4") == tuned  # no entry of its own: the base's
    assert adroit_settings("door", pull_ahead=0.2)["pull_ahead"] == 0.2
    assert adroit_expert("door", latch_open=0.9).params["latch_open"] == 0.9
    with pytest.raises(ValueError, match="expert=mpc"):
        adroit_settings("hammer")
    with pytest.raises(ValueError, match="unknown Adroit controller parameter"):
        adroit_settings("door", pull=1.0)
    with pytest.raises(ValueError, match="unknown parameter"):
        AdroitDoorExpert("door", params={"nope": 1.0})
    with pytest.raises(TypeError, match="MuJoCo Adroit env"):
        adroit_expert("door").attach(make_env("pendulum", seed=0))


@pytest.mark.parametrize("task", ["door", "door-friction4"])
def test_collect_one_episode(task: str) -> None:
    demos = collect_demos(
        adroit_expert(task), task, n=1, seed=10_000, only_successful=False, progress=False
    )
    traj = demos[0]
    assert demos.expert == "adroit" and traj.task == "door" and len(traj.acts) == 200
    assert traj.domain.name == ("default" if task == "door" else "door-friction4")
    if task == "door-friction4":  # the physics it was collected in is recorded
        assert traj.domain.overrides == {"geom_friction": {"body:door": (4.0, 4.0, 4.0)}}
    assert np.isfinite(traj.obs).all() and traj.acts.dtype == np.float32


def test_opens_the_door() -> None:
    """Seed 10_000 is one the tuned controller opens (docs/experts.md: 46 of 50 seeds)."""
    env = make_env("door", seed=0)
    obs, _ = env.reset(seed=10_000)
    expert = adroit_expert("door")
    expert.attach(env)
    hinge = env.unwrapped.model.jnt_qposadr[env.unwrapped.model.joint("door_hinge").id]
    successes = 0
    for _ in range(200):
        obs, _, _, _, info = env.step(expert.predict(obs)[0])
        successes += bool(info["success"])
    assert env.unwrapped.data.qpos[hinge] >= 1.35 and successes >= 25 and info["is_success"]


def test_shift_variants_change_the_mujoco_model() -> None:
    def door_friction(name: str) -> np.ndarray:
        model = make_env(name, seed=0).unwrapped.model
        body = model.body("door").id
        return model.geom_friction[model.geom_bodyid == body]

    def hammer_mass(name: str) -> float:
        model = make_env(name, seed=0).unwrapped.model
        return float(model.body_mass[model.body("Object").id])

    np.testing.assert_allclose(door_friction("door")[:, 0], 1.0)
    np.testing.assert_allclose(door_friction("door-friction4"), 4.0)
    assert hammer_mass("hammer") == pytest.approx(0.253442)
    assert hammer_mass("hammer-mass1") == pytest.approx(1.0)


def test_run_collect_with_the_adroit_expert(tmp_path: Path) -> None:
    with initialize_config_dir(config_dir=str(dtail.cli.config_dir()), version_base="1.3"):
        cfg = compose(
            "config",
            overrides=[
                "experiment=collect",
                f"output_dir={tmp_path}",
                "env=door",
                "expert=adroit",
                "n_demos=1",
                "only_successful=false",
                "+expert.params.pull_ahead=0.45",
            ],
        )
    result = run_collect(cfg)
    assert result["expert"] == "adroit" and result["episodes"] == 1
    assert result["adroit"]["pull_ahead"] == 0.45


def test_validation_refuses_adroit_for_hammer() -> None:
    from dtail.cli import run_job

    overrides = ["experiment=collect", "env=hammer", "expert=adroit", "n_demos=1"]
    with initialize_config_dir(config_dir=str(dtail.cli.config_dir()), version_base="1.3"):
        cfg = compose("config", overrides=overrides)
    with pytest.raises(SystemExit, match="expert=adroit: env 'hammer' has no scripted Adroit"):
        run_job(cfg, overrides=overrides)
