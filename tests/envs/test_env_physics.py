"""Physics overrides change the MuJoCo model, are recorded, and are validated."""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
import pytest

import dtail.envs as envs


def _model(env: Any) -> Any:
    return env.unwrapped.model


def _body(model: Any, name: str) -> int:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)


def test_hammer_mass1_sets_object_mass() -> None:
    default, heavy = envs.make_env("hammer"), envs.make_env("hammer-mass1")
    obj = _body(_model(default), "Object")
    assert _model(default).body_mass[obj] == pytest.approx(0.253442)
    assert _model(heavy).body_mass[obj] == 1.0
    others = np.arange(_model(default).nbody) != obj
    np.testing.assert_array_equal(
        _model(heavy).body_mass[others], _model(default).body_mass[others]
    )
    assert _model(heavy).body_subtreemass[obj] == 1.0  # mj_setConst ran
    assert heavy.get_wrapper_attr("physics") == {"body_mass": {"Object": 1.0}}
    assert heavy.get_wrapper_attr("physics_defaults") == {"body_mass": {"Object": 0.253442}}
    assert default.get_wrapper_attr("physics") == {}


def test_door_friction4_sets_the_door_leaf_geoms() -> None:
    default, shifted = _model(envs.make_env("door")), _model(envs.make_env("door-friction4"))
    door = _body(default, "door")
    leaf = np.flatnonzero(default.geom_bodyid == door)
    assert leaf.tolist() == [54, 55, 56]  # box panel + two edge cylinders (docs/envs.md)
    np.testing.assert_array_equal(
        default.geom_friction[leaf], [[1, 1, 1], [1, 0.5, 0.01], [1, 0.5, 0.01]]
    )
    np.testing.assert_array_equal(shifted.geom_friction[leaf], np.full((3, 3), 4.0))
    rest = np.setdiff1d(np.arange(default.ngeom), leaf)
    np.testing.assert_array_equal(shifted.geom_friction[rest], default.geom_friction[rest])


def test_generic_overrides_read_back() -> None:
    physics = {
        "body_mass": {"latch": 5.0},
        "geom_friction": {"C_palm0": [2.0, 0.1, 0.02]},
        "dof_damping": {"door_hinge": 3.0},
    }
    env = envs.make_env("door", physics=physics)
    model = _model(env)
    assert model.body_mass[_body(model, "latch")] == 5.0
    geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "C_palm0")
    np.testing.assert_array_equal(model.geom_friction[geom], [2.0, 0.1, 0.02])
    hinge = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "door_hinge")
    assert model.dof_damping[model.jnt_dofadr[hinge]] == 3.0
    assert env.get_wrapper_attr("physics") == physics
    env.reset(seed=0)
    env.step(env.action_space.sample())


def test_caller_overrides_extend_a_variant_and_rebuild_from_spec() -> None:
    env = envs.make_env("hammer-mass1", physics={"body_mass": {"Object": 2.0, "nail": 0.1}})
    assert env.get_wrapper_attr("physics") == {"body_mass": {"Object": 2.0, "nail": 0.1}}
    rebuilt = env.spec.make()
    assert _model(rebuilt).body_mass[_body(_model(rebuilt), "Object")] == 2.0


def test_metaworld_overrides() -> None:
    env = envs.make_env("window-open", seed=0, physics={"body_mass": {"window": 3.0}})
    assert _model(env).body_mass[_body(_model(env), "window")] == 3.0
    env.reset()


def test_unknown_name_lists_valid_names() -> None:
    with pytest.raises(ValueError, match=r"unknown MuJoCo name 'Objekt'.*'Object'.*Valid names:"):
        envs.make_env("hammer", physics={"body_mass": {"Objekt": 1.0}})
    with pytest.raises(ValueError, match=r"'door'; did you mean 'body:door'\?.*body:latch"):
        envs.make_env("door", physics={"geom_friction": {"door": [4, 4, 4]}})
    with pytest.raises(ValueError, match=r"unknown MuJoCo name 'hinge'.*door_hinge"):
        envs.make_env("door", physics={"dof_damping": {"hinge": 1.0}})


def test_invalid_override_leaves_model_untouched() -> None:
    from dtail.envs import apply_physics

    env = envs.make_env("hammer")
    model = _model(env)
    before = model.body_mass.copy()
    with pytest.raises(ValueError):
        apply_physics(model, env.unwrapped.data, {"body_mass": {"Object": 1.0, "nope": 2.0}})
    np.testing.assert_array_equal(model.body_mass, before)


def test_unknown_kind_lists_kinds() -> None:
    with pytest.raises(
        ValueError,
        match="unknown physics override kind 'mass'; known kinds: "
        "body_mass, geom_friction, dof_damping",
    ):
        envs.make_env("hammer", physics={"mass": {"Object": 1.0}})


@pytest.mark.parametrize("name", ["pendulum", "cartpole", "cartpole-continuous", "acrobot"])
def test_non_mujoco_env_rejects_overrides(name: str) -> None:
    with pytest.raises(ValueError, match="MuJoCo envs only"):
        envs.make_env(name, physics={"body_mass": {"pole": 1.0}})
    with pytest.raises(ValueError, match="MuJoCo envs only"):
        envs.make_vec_env(name, 2, seed=0, physics={"body_mass": {"pole": 1.0}})
    assert envs.make_env(name, physics={}).get_wrapper_attr("physics") == {}


@pytest.mark.parametrize(
    ("physics", "message"),
    [
        ({"geom_friction": {"C_palm0": [1.0, 2.0]}}, "3 floats"),
        ({"body_mass": {"Object": -1.0}}, "non-negative"),
        ({"body_mass": {"Object": 0.0}}, "positive mass"),
        ({"dof_damping": {"OBJRx": float("nan")}}, "finite"),
        ({"body_mass": {"Object": "heavy"}}, "numeric"),
        ({"body_mass": [1.0]}, "mapping"),
    ],
)
def test_bad_values(physics: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        envs.make_env("hammer", physics=physics)
