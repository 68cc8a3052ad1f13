"""The Adroit experts without planning (the scripted door controller, the hammer's
reference replay), the collect job with them, and the shift variants."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

import dtail.cli
from dtail.envs import make_env
from dtail.experts import (
    AdroitDoorExpert,
    AdroitHammerExpert,
    adroit_expert,
    adroit_settings,
    collect_demos,
    hammer_references,
)
from dtail.experts.adroit_hammer import save_hammer_references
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
    with pytest.raises(ValueError, match="no scripted Adroit controller for 'pendulum'"):
        adroit_settings("pendulum")
    with pytest.raises(ValueError, match="AdroitDoorExpert is for door"):
        AdroitDoorExpert("hammer")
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


def test_hold_action_keeps_the_arm_where_it_is() -> None:
    with pytest.raises(RuntimeError, match="call attach"):
        adroit_expert("door").hold_action()
    moved = {}
    for hold in (False, True):
        env, expert = make_env("door", seed=0), adroit_expert("door")
        obs, _ = env.reset(seed=10_000)
        expert.attach(env)
        for _ in range(60):  # reach the handle and close the hand on it
            obs, *_ = env.step(expert.predict(obs)[0])
        arm = expert.qadr[expert.arm]
        before = env.unwrapped.data.qpos[arm].copy()
        for _ in range(60):
            obs, *_ = env.step(expert.hold_action() if hold else expert.predict(obs)[0])
        moved[hold] = float(np.abs(env.unwrapped.data.qpos[arm] - before).max())
    # held: still within 2 cm / 0.02 rad; the controller's own actions turn and pull
    assert moved[True] < 0.02 < moved[False], moved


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


def test_validation_refuses_adroit_for_other_tasks() -> None:
    from dtail.cli import run_job

    overrides = ["experiment=collect", "env=pendulum", "expert=adroit", "n_demos=1"]
    with initialize_config_dir(config_dir=str(dtail.cli.config_dir()), version_base="1.3"):
        cfg = compose("config", overrides=overrides)
    with pytest.raises(SystemExit, match="expert=adroit: env 'pendulum' has no scripted Adroit"):
        run_job(cfg, overrides=overrides)


# --- the hammer: reference replay (dtail.experts.adroit_hammer) ---------------------------


def test_hammer_settings_and_errors() -> None:
    assert adroit_settings("hammer")["verify"] == 1.0  # tuned/adroit.yaml's hammer entry
    assert adroit_settings("hammer-mass1") == adroit_settings("hammer")
    expert = adroit_expert("hammer", search_tries=3)
    assert isinstance(expert, AdroitHammerExpert) and expert.params["search_tries"] == 3.0
    assert {r.task for r in expert.references} == {"hammer"}
    assert {r.task for r in adroit_expert("hammer-mass1").references} == {"hammer-mass1"}
    with pytest.raises(ValueError, match="unknown Adroit controller parameter"):
        adroit_settings("hammer", pull_ahead=0.3)  # a door parameter
    with pytest.raises(ValueError, match="unknown parameter"):
        AdroitHammerExpert("hammer", params={"nope": 1.0})
    with pytest.raises(ValueError, match="verify must be 0 or 1"):
        adroit_expert("hammer", verify=0.5)
    with pytest.raises(ValueError, match="search_tries must be an integer >= 0"):
        adroit_expert("hammer", search_tries=-1)
    with pytest.raises(ValueError, match="hammer and its variants"):
        AdroitHammerExpert("door")
    with pytest.raises(TypeError, match="MuJoCo Adroit hammer env"):
        adroit_expert("hammer").attach(make_env("pendulum", seed=0))


def test_hammer_library_covers_every_board_height(tmp_path: Path) -> None:
    for task in ("hammer", "hammer-mass1"):
        refs = hammer_references(task)
        assert refs and all(r.actions.shape[1] == 26 and r.low <= r.board_z <= r.high for r in refs)
        covered = [any(r.low <= z <= r.high for r in refs) for z in np.linspace(0.103, 0.248, 30)]
        assert all(covered), task
    path = tmp_path / "refs.npz"
    save_hammer_references(list(hammer_references("hammer-mass1")[:2]), path)
    back = hammer_references(path=path)
    assert [r.board_z for r in back] == [r.board_z for r in hammer_references("hammer-mass1")[:2]]
    np.testing.assert_array_equal(back[0].actions, hammer_references("hammer-mass1")[0].actions)


def test_hammer_actions_are_valid_and_the_env_is_only_read() -> None:
    expert = adroit_expert("hammer")
    env = make_env("hammer", seed=0)
    obs, _ = env.reset(seed=7)
    with pytest.raises(RuntimeError, match="attach"):
        expert.predict(obs)
    data = env.unwrapped.data
    qpos, qvel = data.qpos.copy(), data.qvel.copy()
    expert.attach(env)  # simulates candidates in a copy
    np.testing.assert_array_equal(data.qpos, qpos)
    np.testing.assert_array_equal(data.qvel, qvel)
    assert expert.simulated >= 1 and expert.chosen is not None and expert.chosen[2] >= 30
    for _ in range(30):
        action, state = expert.predict(obs)
        assert state is None and action.dtype == np.float32 and action.shape == (26,)
        assert env.action_space.contains(action)
        obs, *_ = env.step(action)


def test_hammer_simulation_is_the_episode() -> None:
    """The simulated success steps of the chosen sequence are the env's own (determinism)."""
    env = make_env("hammer", seed=0)
    env.reset(seed=10_003)
    expert = adroit_expert("hammer")
    expert.attach(env)
    assert expert.chosen[2] == 30  # the check stops counting at min_success_steps
    predicted = expert.simulate(expert.plan)  # all 200 steps, from the reset state again
    successes = 0
    for _ in range(200):
        *_, info = env.step(expert.predict(None)[0])
        successes += bool(info["success"])
    assert successes == predicted and successes >= 25 and info["is_success"]


@pytest.mark.parametrize("task", ["hammer", "hammer-mass1"])
def test_hammer_collect_one_episode(task: str) -> None:
    expert = adroit_expert(task)
    demos = collect_demos(expert, task, n=1, seed=10_000, only_successful=False, progress=False)
    traj = demos[0]
    assert demos.expert == "adroit" and traj.task == "hammer" and len(traj.acts) == 200
    assert traj.success  # the nail is driven in
    assert expert.references[expert.chosen[0]].task == task  # a reference made in its model
    if task == "hammer-mass1":  # acted in the heavier model, and that is recorded
        assert traj.domain.name == "hammer-mass1"
        assert traj.domain.overrides == {"body_mass": {"Object": 1.0}}
        assert float(expert.model.body_mass[expert.model.body("Object").id]) == 1.0


def test_hammer_mass_shift_is_real_for_replay() -> None:
    """hammer's references replayed in hammer-mass1 do not lift the 4x heavier hammer; the
    check in the env's own model sees it and falls back to the search."""
    env = make_env("hammer-mass1", seed=0)
    env.reset(seed=10_000)
    replay = AdroitHammerExpert("hammer", params={"verify": 0})
    replay.attach(env)
    successes = sum(bool(env.step(replay.predict(None)[0])[4]["success"]) for _ in range(200))
    assert successes == 0
    env.reset(seed=10_000)
    checked = AdroitHammerExpert("hammer", params={"search_tries": 2}, seed=1)
    checked.attach(env)
    assert checked.simulated == len(checked.references) + 2  # every candidate failed
    assert checked.chosen[2] < 30


def test_run_collect_with_the_hammer_expert(tmp_path: Path) -> None:
    with initialize_config_dir(config_dir=str(dtail.cli.config_dir()), version_base="1.3"):
        cfg = compose(
            "config",
            overrides=[
                "experiment=collect",
                f"output_dir={tmp_path}",
                "env=hammer-mass1",
                "expert=adroit",
                "n_demos=1",
                "+expert.params.search_tries=5",
            ],
        )
    result = run_collect(cfg)
    assert result["expert"] == "adroit" and result["episodes"] == 1
    assert result["adroit"]["search_tries"] == 5.0 and result["adroit"]["verify"] == 1.0
