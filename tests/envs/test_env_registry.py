"""The registry: names, entries, TaskInfo records, unknown-name errors, lazy imports."""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import pytest

import dtail.envs as envs
from dtail.envs import SuccessRule, TaskEntry, TaskInfo

CLASSIC = ["pendulum", "cartpole", "cartpole-continuous", "acrobot"]
ADROIT = ["door", "hammer", "door-friction4", "hammer-mass1"]


def test_every_metaworld_v3_task_is_registered_by_short_name() -> None:
    import metaworld

    names = set(envs.task_names())
    for full in metaworld.ALL_V3_ENVIRONMENTS:
        short = "mw-hammer" if full == "hammer-v3" else full.removesuffix("-v3")
        assert short in names, full
    assert {"window-open", "window-close", "drawer-open"} <= names


def test_registry_lists_every_name_once() -> None:
    names = envs.task_names()
    assert len(names) == len(set(names)) == 4 + 50 + 4
    assert set(CLASSIC + ADROIT) <= set(names)
    assert [info.name for info in envs.list_tasks()] == names


@pytest.mark.parametrize(
    ("name", "horizon", "source"),
    [
        ("pendulum", 200, "Pendulum-v1"),
        ("cartpole", 500, "CartPole-v1"),
        ("cartpole-continuous", 500, "CartPole-v1"),
        ("acrobot", 500, "Acrobot-v1"),
        ("window-open", 500, "window-open-v3"),
        ("door", 200, "AdroitHandDoor-v1"),
        ("hammer", 200, "AdroitHandHammer-v1"),
        ("hammer-mass1", 200, "AdroitHandHammer-v1"),
    ],
)
def test_entries_state_horizon_source_and_success(name: str, horizon: int, source: str) -> None:
    entry = envs.get_task(name)
    assert isinstance(entry, TaskEntry)
    assert entry is envs.env_spec(name)
    assert entry.horizon == horizon
    assert source in entry.source
    assert isinstance(entry.success, SuccessRule) and entry.success.description


def test_task_info_records() -> None:
    infos = {info.name: info for info in envs.list_tasks()}
    assert all(isinstance(info, TaskInfo) and info.success for info in infos.values())
    pendulum = infos["pendulum"]
    assert pendulum.horizon == 200 and "last 50 steps" in pendulum.success
    assert pendulum.observation_space.shape == (3,)
    assert isinstance(pendulum.action_space, gym.spaces.Box)
    assert pendulum.action_space.shape == (1,)
    assert isinstance(infos["acrobot"].action_space, gym.spaces.Discrete)
    assert infos["acrobot"].observation_space.shape == (6,)
    assert infos["hammer-mass1"].physics == {"body_mass": {"Object": 1.0}}
    assert infos["hammer-mass1"].variant_of == "hammer"


def test_env_horizon_is_the_registry_horizon() -> None:
    for name in CLASSIC:
        env = envs.make_env(name)
        assert env.spec is not None and env.spec.max_episode_steps == envs.get_task(name).horizon
        env.close()


def test_unknown_name_suggests_close_matches() -> None:
    with pytest.raises(ValueError, match=r"unknown env 'pendulm'; did you mean 'pendulum'\?") as e:
        envs.make_env("pendulm")
    assert "Known: pendulum, cartpole" in str(e.value)
    with pytest.raises(ValueError, match=r"did you mean 'window-open'"):
        envs.get_task("window-opn")
    with pytest.raises(ValueError, match=r"unknown env 'zzz' Known:"):
        envs.get_task("zzz")


def test_import_is_light(tmp_path) -> None:
    code = (
        "import sys, dtail.envs as e; e.get_task('pendulum'); "
        "heavy = [m for m in ('metaworld', 'mujoco', 'gymnasium_robotics') if m in sys.modules]; "
        "assert not heavy, heavy"
    )
    # run outside the source tree, so the installed package (with its built module) is used
    subprocess.run([sys.executable, "-c", code], check=True, cwd=tmp_path)


def test_env_configs_name_registered_tasks() -> None:
    from pathlib import Path

    from omegaconf import OmegaConf

    import dtail

    folder = Path(dtail.__file__).parent / "configs" / "env"
    expected = {*CLASSIC, *ADROIT, "window-open", "window-close"}
    configs = {path.stem: OmegaConf.load(path) for path in folder.glob("*.yaml")}
    assert expected <= set(configs)
    for stem, config in configs.items():
        assert set(config) == {"name", "physics"}, stem
        assert config.name == stem and envs.get_task(config.name)


def test_physics_from_an_omegaconf_config() -> None:
    from omegaconf import OmegaConf

    config = OmegaConf.create(
        {"name": "door", "physics": {"geom_friction": {"body:door": [2, 2, 2]}}}
    )
    env = envs.make_env(config.name, physics=config.physics)
    assert env.get_wrapper_attr("physics") == {"geom_friction": {"body:door": [2.0, 2.0, 2.0]}}
