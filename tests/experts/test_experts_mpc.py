"""The MPPI expert: settings, a smoke run on door, and (slow) that it opens the door."""

from __future__ import annotations

import numpy as np
import pytest

from dtail.envs import make_env
from dtail.experts import MPPIConfig, collect_demos, mpc_expert, mpc_settings


def test_smoke_door_tiny_budget() -> None:
    expert = mpc_expert("door", seed=0, horizon=3, n_samples=4)
    env = make_env("door", seed=0)
    obs, _ = env.reset(seed=0)
    with pytest.raises(RuntimeError, match="attach"):
        expert.predict(obs)
    expert.attach(env)
    data = env.unwrapped.data
    for _ in range(3):
        qpos = data.qpos.copy()
        action, state = expert.predict(obs)
        np.testing.assert_array_equal(data.qpos, qpos)  # planning leaves the env untouched
        assert action.shape == (28,) and action.dtype == np.float32 and state is None
        assert np.all(np.abs(action) <= 1.0) and np.all(np.isfinite(action))
        assert env.action_space.contains(action)
        obs, *_ = env.step(action)
    assert expert.plan_seconds > 0


def test_seeded_and_reproducible() -> None:
    def actions(seed: int) -> np.ndarray:
        expert = mpc_expert("hammer", seed=seed, horizon=2, n_samples=3)
        env = make_env("hammer", seed=0)
        obs, _ = env.reset(seed=1)
        expert.attach(env)
        return expert.predict(obs)[0]

    np.testing.assert_array_equal(actions(0), actions(0))
    assert not np.array_equal(actions(0), actions(1))


def test_settings_and_errors() -> None:
    assert mpc_settings("hammer-mass1") == mpc_settings("hammer")
    assert mpc_settings("door", n_samples=8).n_samples == 8
    with pytest.raises(ValueError, match="no MPC expert for 'pendulum'"):
        mpc_settings("pendulum")
    with pytest.raises(ValueError, match="unknown MPC setting"):
        mpc_settings("door", samples=3)
    with pytest.raises(ValueError, match="n_samples"):
        MPPIConfig(n_samples=1)
    with pytest.raises(ValueError, match="reward"):
        MPPIConfig(reward="sparse")
    with pytest.raises(ValueError, match="unknown weight"):
        mpc_expert("door", seed=0, reward_weights={"nope": 1.0})
    with pytest.raises(ValueError, match="replan_every"):
        MPPIConfig(horizon=4, replan_every=5)
    with pytest.raises(ValueError, match="noslip_iterations"):
        MPPIConfig(noslip_iterations=-1)
    with pytest.raises(ValueError, match="hold_when_solved"):
        MPPIConfig(hold_when_solved=-2)


def test_hammer_tiny_budget_collects_an_episode() -> None:
    expert = mpc_expert("hammer", seed=0, horizon=2, n_samples=2)
    demos = collect_demos(expert, "hammer", n=1, seed=3, only_successful=False, progress=False)
    traj = demos[0]
    assert demos.expert == "mpc" and len(traj.acts) == 200 and traj.acts.shape == (200, 26)
    assert np.all(np.abs(traj.acts) <= 1.0) and np.isfinite(traj.obs).all()


def test_planning_model_is_a_copy_with_its_own_solver_setting() -> None:
    env = make_env("hammer-mass1", seed=0)
    env.reset(seed=0)
    expert = mpc_expert("hammer-mass1", seed=0, horizon=2, n_samples=2, noslip_iterations=0)
    expert.attach(env)
    model = env.unwrapped.model
    assert expert.plan_model is not model and model.opt.noslip_iterations == 20
    assert expert.plan_model.opt.noslip_iterations == 0
    body = model.body("Object").id
    assert expert.plan_model.body_mass[body] == model.body_mass[body] == 1.0  # shifted physics
    # plan_task: plan in the default hammer's physics while acting in hammer-mass1
    default = mpc_expert("hammer-mass1", seed=0, horizon=2, n_samples=2, plan_task="hammer")
    default.attach(env)
    assert default.plan_model.body_mass[body] == pytest.approx(0.253442)
    board = model.body("nail_board").id  # this episode's layout is copied over
    np.testing.assert_array_equal(default.plan_model.body_pos[board], model.body_pos[board])
    assert default.predict(None)[0].shape == (26,)
    with pytest.raises(ValueError, match="hamer"):
        MPPIConfig(plan_task="hamer")


def test_replan_every_executes_the_plan_in_between() -> None:
    env = make_env("door", seed=0)
    obs, _ = env.reset(seed=0)
    expert = mpc_expert("door", seed=0, horizon=4, n_samples=3, replan_every=2)
    expert.attach(env)
    obs, *_ = env.step(expert.predict(obs)[0])  # step 0: plans
    planned = expert.nominal.copy()  # already shifted by one step
    action, _ = expert.predict(obs)  # step 1: executes the plan, no planning
    np.testing.assert_array_equal(action, planned[0].astype(np.float32))
    np.testing.assert_array_equal(expert.nominal[:-1], planned[1:])
    obs, *_ = env.step(action)
    shifted = expert.nominal.copy()
    expert.predict(obs)  # step 2: plans again
    assert not np.array_equal(expert.nominal[:-1], shifted[1:])


def test_hold_when_solved_stops_planning_while_solved() -> None:
    import mujoco

    env = make_env("door", seed=0)
    obs, _ = env.reset(seed=0)
    unwrapped = env.unwrapped
    hinge = unwrapped.model.jnt_qposadr[unwrapped.model.joint("door_hinge").id]
    unwrapped.data.qpos[hinge] = 1.5  # an open door
    mujoco.mj_forward(unwrapped.model, unwrapped.data)
    expert = mpc_expert("door", seed=0, horizon=3, n_samples=3, hold_when_solved=2)
    expert.attach(env)
    first, _ = expert.predict(obs)  # solved once: still plans
    nominal = expert.nominal.copy()
    second, _ = expert.predict(obs)  # solved twice: holds the last action, no planning
    np.testing.assert_array_equal(first, second)
    np.testing.assert_array_equal(expert.nominal, nominal)
    unwrapped.data.qpos[hinge] = 0.0  # closed again: it plans again
    third, _ = expert.predict(obs)
    assert not np.array_equal(expert.nominal, nominal)
    assert third.shape == (28,)


@pytest.mark.slow
def test_mpc_opens_the_door() -> None:
    demos = collect_demos(
        mpc_expert("door", seed=0), "door", n=1, seed=100, max_attempts=2, progress=False
    )
    assert demos[0].success and demos.expert == "mpc"
