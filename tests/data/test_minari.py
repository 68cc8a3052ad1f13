"""to_minari / from_minari: round trips through Minari's on-disk format, and reading
D4RL-style Adroit human datasets (synthetic, made here; nothing is downloaded)."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("minari")
pytest.importorskip("h5py", reason="Minari's default hdf5 storage needs h5py (minari[hdf5])")

import gymnasium as gym
import minari
from minari.data_collector.episode_buffer import EpisodeBuffer
from minari.dataset.minari_storage import MinariStorage

from dtail.data import Demonstrations, Domain, Trajectory, from_minari, to_minari


@pytest.fixture
def root(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A private local Minari root."""
    path = tmp_path / "minari"
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(path))
    return path


def make_demos(*, discrete: bool = False, n: int = 3, seed: int = 0) -> Demonstrations:
    rng = np.random.default_rng(seed)
    trajs = []
    for i in range(n):
        T = 5 + 2 * i
        trajs.append(
            Trajectory(
                obs=rng.normal(size=(T + 1, 4)),
                acts=rng.integers(0, 3, size=T) if discrete else rng.normal(size=(T, 2)),
                rews=rng.normal(size=T) if i != 1 else None,
                infos=tuple(
                    {"success": k >= T - 2, "dist": np.float32(k / T), "pos": np.full(2, k)}
                    for k in range(T)
                ),
                terminal=i == 0,
                task="cartpole" if discrete else "pendulum",
                domain=Domain("heavy", {"body_mass": {"pole": 2.0}}),
                success=i != 2,
            )
        )
    env_spec = {"horizon": 500, "n_actions": 3} if discrete else {"horizon": 200}
    return Demonstrations(trajs, expert="ppo", seed=11, env_spec=env_spec)


def assert_same(a: Demonstrations, b: Demonstrations) -> None:
    assert len(a) == len(b)
    for name in ("task", "domain", "expert", "seed", "env_spec", "dtail_version", "created"):
        assert getattr(a, name) == getattr(b, name), name
    for ta, tb in zip(a, b, strict=True):
        for name in ("obs", "acts", "rews"):
            x, y = getattr(ta, name), getattr(tb, name)
            if x is None:
                assert y is None, name
                continue
            assert x.dtype == y.dtype and x.shape == y.shape, name
            assert x.tobytes() == y.tobytes(), f"{name} differs in its bits"
        assert (ta.terminal, ta.success) == (tb.terminal, tb.success)


@pytest.mark.parametrize("discrete", [False, True])
def test_round_trip_bit_exact(root: Path, discrete: bool) -> None:
    demos = make_demos(discrete=discrete)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        path = to_minari(demos, "dtail/test/ppo-v0")
    assert path == root / "dtail" / "test" / "ppo-v0"
    back = from_minari("dtail/test/ppo-v0")
    assert_same(demos, back)
    info = back[0].infos[-1]
    assert info["success"] is True and info["dist"] == pytest.approx(4 / 5)
    np.testing.assert_array_equal(info["pos"], [4, 4])


def test_export_is_a_plain_minari_dataset(root: Path) -> None:
    demos = make_demos()
    to_minari(demos, "dtail/test/ppo-v0", description="unit test", author="dtail")
    assert "dtail/test/ppo-v0" in minari.list_local_datasets()
    ds = minari.load_dataset("dtail/test/ppo-v0")
    assert ds.total_episodes == 3 and ds.total_steps == demos.n_transitions
    assert ds.observation_space == gym.spaces.Box(-np.inf, np.inf, (4,), np.float32)
    ep = ds[0]
    np.testing.assert_array_equal(ep.observations, demos[0].obs)
    assert ep.terminations[-1] and not ep.truncations[-1]
    assert ds[1].truncations[-1] and not ds[1].terminations.any()
    np.testing.assert_array_equal(ds[1].rewards, 0.0)  # missing rewards are zeros there


@pytest.mark.parametrize("form", ["folder", "data_folder", "id"])
def test_from_minari_accepts_paths_and_ids(root: Path, tmp_path: Path, form: str) -> None:
    demos = make_demos(n=1)
    folder = to_minari(demos, "solo-v1", data_path=tmp_path / "elsewhere")
    arg = {"folder": folder, "data_folder": folder / "data", "id": "solo-v1"}[form]
    if form == "id":
        to_minari(demos, "solo-v1")  # the same under the MINARI_DATASETS_PATH root
    assert_same(demos, from_minari(arg))


def test_act_bounds_from_env_spec(root: Path) -> None:
    trajs = [Trajectory(obs=np.zeros((3, 2)), acts=np.zeros((2, 2)), task="t")]
    demos = Demonstrations(trajs, expert="e", env_spec={"act_low": -1.0, "act_high": [1, 2]})
    to_minari(demos, "bounds-v0")
    space = minari.load_dataset("bounds-v0").action_space
    np.testing.assert_array_equal(space.low, [-1, -1])
    np.testing.assert_array_equal(space.high, [1, 2])


def test_existing_dataset_and_overwrite(root: Path) -> None:
    to_minari(make_demos(seed=0), "dup-v0")
    with pytest.raises(ValueError, match="already exists"):
        to_minari(make_demos(seed=1), "dup-v0")
    second = make_demos(seed=1)
    to_minari(second, "dup-v0", overwrite=True)
    assert_same(second, from_minari("dup-v0"))
    assert sorted(p.name for p in root.iterdir()) == ["dup-v0"]


def test_malformed_id(root: Path) -> None:
    with pytest.raises(ValueError, match="malformed Minari dataset id 'no version'"):
        to_minari(make_demos(), "no version")
    with pytest.raises(ValueError, match="malformed"):
        to_minari(make_demos(), "missing-version")


def test_interrupted_export_leaves_nothing(root: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def explode(self, episodes):  # type: ignore[no-untyped-def]
        raise KeyboardInterrupt

    from minari.dataset._storages.hdf5_storage import HDF5Storage

    monkeypatch.setattr(HDF5Storage, "update_episodes", explode)
    with pytest.raises(KeyboardInterrupt):
        to_minari(make_demos(), "crash-v0")
    assert list(root.iterdir()) == []


def test_missing_dataset(root: Path, tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="dtail never downloads"):
        from_minari("D4RL/door/human-v2")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="holds no Minari dataset"):
        from_minari(tmp_path / "empty")


def test_non_flat_spaces_are_refused(root: Path) -> None:
    storage = MinariStorage.new(
        _data_dir(root, "img-v0"),
        observation_space=gym.spaces.Box(0, 1, (2, 2), np.float32),
        action_space=gym.spaces.Discrete(2),
    )
    storage.update_metadata({"dataset_id": "img-v0", "minari_version": minari.__version__})
    with pytest.raises(ValueError, match=r"flat Box observations"):
        from_minari("img-v0")


# -- D4RL-style Adroit human data --------------------------------------------------------


def _data_dir(root: Path, dataset_id: str) -> Path:
    path = root / dataset_id / "data"
    path.parent.mkdir(parents=True)
    return path


def _adroit_episodes(
    rng: np.random.Generator, d_s: int, d_a: int, success_steps: list[int], T: int = 40
) -> list[EpisodeBuffer]:
    """Episodes shaped like Minari's D4RL Adroit human data: float64 states (T+1, d_s),
    float32 actions (T, d_a) in [-1, 1], truncated at the end, and infos recorded by
    Minari's DataCollector (T+1 entries: the reset info first) with a bool "success"."""
    episodes = []
    for n_success in success_steps:
        success = np.zeros(T + 1, dtype=np.bool_)
        success[T + 1 - n_success :] = True
        truncations = np.zeros(T, dtype=np.bool_)
        truncations[-1] = True
        episodes.append(
            EpisodeBuffer(
                observations=rng.normal(size=(T + 1, d_s)),
                actions=rng.uniform(-1, 1, size=(T, d_a)).astype(np.float32),
                rewards=rng.normal(size=T),  # type: ignore[arg-type]
                terminations=np.zeros(T, dtype=np.bool_),  # type: ignore[arg-type]
                truncations=truncations,  # type: ignore[arg-type]
                infos={"success": success, "qpos": rng.normal(size=(T + 1, 30))},
            )
        )
    return episodes


def test_d4rl_door_human(root: Path) -> None:
    rng = np.random.default_rng(0)
    episodes = _adroit_episodes(rng, 39, 28, success_steps=[30, 10, 25])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Minari warns about the missing author, env, ...
        minari.create_dataset_from_buffers(
            "D4RL/door/human-v2",
            episodes,
            observation_space=gym.spaces.Box(-np.inf, np.inf, (39,), np.float64),
            action_space=gym.spaces.Box(-1.0, 1.0, (28,), np.float32),
        )
    demos = from_minari("D4RL/door/human-v2")
    assert demos.task == "door" and demos.expert == "human" and demos.domain == Domain()
    assert len(demos) == 3 and demos.obs_dim == 39 and demos.act_dim == 28
    # success = info["success"] on >= 25 steps (DESIGN §3); the reset entry doesn't count
    assert [t.success for t in demos] == [True, False, True]
    assert not any(t.terminal for t in demos)
    for traj, ep in zip(demos, episodes, strict=True):
        np.testing.assert_array_equal(traj.obs, np.asarray(ep.observations, np.float32))
        np.testing.assert_array_equal(traj.acts, ep.actions)
        np.testing.assert_array_equal(traj.rews, np.asarray(ep.rewards, np.float32))
        assert len(traj.infos) == len(traj)
        assert ep.infos is not None
        assert [i["success"] for i in traj.infos] == list(ep.infos["success"][1:])
        np.testing.assert_array_equal(traj.infos[0]["qpos"], ep.infos["qpos"][1])
    assert demos.env_spec["act_low"] == [-1.0] * 28
    assert demos.env_spec["minari_dataset_id"] == "D4RL/door/human-v2"
    demos.check_compatible(task="door", obs_dim=39, act_dim=28)
    buf = demos.to_buffer()
    assert len(buf) == demos.n_transitions == 120


def test_d4rl_style_hammer_by_env_id(root: Path) -> None:
    """A dataset whose id says nothing of the task maps by its env id; infos of length T."""
    rng = np.random.default_rng(1)
    env_spec = gym.envs.registration.EnvSpec(
        "AdroitHandHammer-v1", entry_point="nowhere:Nothing", max_episode_steps=200
    )
    storage = MinariStorage.new(
        _data_dir(root, "mine/adroit-v0"),
        observation_space=gym.spaces.Box(-np.inf, np.inf, (46,), np.float64),
        action_space=gym.spaces.Box(-1.0, 1.0, (26,), np.float32),
        env_spec=env_spec,
    )
    storage.update_metadata({"dataset_id": "mine/adroit-v0", "minari_version": minari.__version__})
    episodes = _adroit_episodes(rng, 46, 26, success_steps=[26, 3])
    for ep in episodes:
        assert ep.infos is not None
        ep.infos["success"] = ep.infos["success"][1:]
    storage.update_episodes(episodes)
    demos = from_minari(root / "mine" / "adroit-v0")
    assert demos.task == "hammer" and demos.obs_dim == 46 and demos.act_dim == 26
    assert demos.env_spec["env_id"] == "AdroitHandHammer-v1"
    assert demos.env_spec["horizon"] == 200
    assert [t.success for t in demos] == [True, False]
    assert "success" in demos[0].infos[0] and "qpos" in demos[0].infos[0]
    lean = from_minari(
        root / "mine" / "adroit-v0", task="hammer-heavy", success_min_steps=1, with_infos=False
    )
    assert lean.task == "hammer-heavy" and lean[0].infos == ()
    assert [t.success for t in lean] == [True, True]


def test_foreign_dataset_without_success_info_warns(root: Path) -> None:
    storage = MinariStorage.new(
        _data_dir(root, "plain-v0"),
        observation_space=gym.spaces.Box(-np.inf, np.inf, (2,), np.float32),
        action_space=gym.spaces.Discrete(2),
    )
    storage.update_metadata(
        {"dataset_id": "plain-v0", "minari_version": minari.__version__, "algorithm_name": "dqn"}
    )
    storage.update_episodes(
        [
            EpisodeBuffer(
                observations=np.zeros((4, 2), np.float32),
                actions=np.array([0, 1, 1]),
                rewards=[1.0, 1.0, 1.0],
                terminations=[False, False, True],
                truncations=[False, False, False],
            )
        ]
    )
    with pytest.warns(UserWarning, match="without info"):
        demos = from_minari("plain-v0")
    assert demos.task == "plain" and demos.expert == "dqn" and demos.discrete
    assert demos[0].terminal and not demos[0].success and demos.env_spec["n_actions"] == 2


def test_dtail_metadata_is_in_metadata_json(root: Path) -> None:
    to_minari(make_demos(), "dtail/test/ppo-v0")
    meta = json.loads((root / "dtail/test/ppo-v0/data/metadata.json").read_text())
    assert meta["algorithm_name"] == "ppo"
    assert meta["dtail"]["task"] == "pendulum"
    assert meta["dtail"]["success"] == [True, True, False]
    assert (root / "dtail" / "namespace_metadata.json").exists()
