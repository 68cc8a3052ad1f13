"""Issue 11, items 2, 3 and 11: no loader of dtail runs code from a file, every flipped bit
of a checkpoint is caught, damaged or incomplete checkpoints are `ValueError`s naming the
user's file (never a temporary one) and leave nothing behind."""

from __future__ import annotations

import base64
import io
import json
import pickle
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from dtail.agents import DTAILGAN, GAIL
from dtail.agents.core.checkpoint import MAGIC, read_checkpoint, write_checkpoint
from dtail.baselines import BC
from dtail.data import Demonstrations, Trajectory, load_demos

TINY = {"n_envs": 1, "n_steps": 8, "batch_size": 8, "eval_every": 0}
OBS = np.linspace(-1, 1, 12, dtype=np.float32).reshape(4, 3)


class _Evil:
    """Unpickling this creates the file `marker` (the stand-in for arbitrary code)."""

    def __init__(self, marker: Path) -> None:
        self.marker = str(marker)

    def __reduce__(self) -> tuple[Any, ...]:
        return (open, (self.marker, "w"))


def _demos() -> Demonstrations:
    rng = np.random.default_rng(0)
    trajs = [
        Trajectory(
            obs=rng.standard_normal((6, 3)).astype(np.float32),
            acts=rng.uniform(-2, 2, (5, 1)).astype(np.float32),
            rews=np.ones(5, np.float32),
            task="pendulum",
            success=True,
        )
        for _ in range(2)
    ]
    return Demonstrations(trajs, expert="scripted", seed=0)


def _model(which: str) -> Any:
    if which == "dtail":
        return DTAILGAN("pendulum", _demos(), config=TINY, seed=0, verbose=0)
    if which == "gail":
        return GAIL("pendulum", _demos(), config=TINY, seed=0, verbose=0)
    return BC("pendulum", _demos(), seed=0)


def _load(cls: type, path: Path) -> Any:
    return cls.load(path) if cls is BC else cls.load(path, verbose=0)


@pytest.fixture(scope="module")
def saved(tmp_path_factory) -> dict[str, tuple[type, bytes, np.ndarray, dict[str, Any]]]:
    """Tiny saved DTAIL-GAN, GAIL and BC: (class, file bytes, actions on OBS, state)."""
    folder = tmp_path_factory.mktemp("ckpt")
    out = {}
    for which in ("dtail", "gail", "bc"):
        model = _model(which)
        path = folder / f"{which}.pt"
        model.save(path)
        state = read_checkpoint(path, fmt=_fmt(type(model)), versions=(1,), what=which)
        out[which] = (type(model), path.read_bytes(), model.predict(OBS)[0], state)
    return out


def _fmt(cls: type) -> str:
    return "dtail.BC" if cls is BC else cls.checkpoint_format


def _flip(data: bytes, bit: int) -> bytes:
    out = bytearray(data)
    out[bit // 8] ^= 1 << (bit % 8)
    return bytes(out)


# -- item 2: nothing untrusted runs -------------------------------------------------------


@pytest.mark.parametrize("which", ["dtail", "gail", "bc"])
@pytest.mark.parametrize("container", ["checksummed", "legacy torch file"])
def test_item2_malicious_pickle_never_runs_in_agent_loaders(tmp_path, which, container) -> None:
    cls = {"dtail": DTAILGAN, "gail": GAIL, "bc": BC}[which]
    marker = tmp_path / "pwned"
    state = {"format": _fmt(cls), "format_version": 1, "critic": _Evil(marker)}
    path = tmp_path / "evil.pt"
    if container == "checksummed":  # a valid checksum: the attacker can compute one
        write_checkpoint(path, state)
        assert path.read_bytes().startswith(MAGIC)
    else:
        torch.save(state, path)
    # the payload works: an unrestricted torch.load would have run it
    probe = tmp_path / "probe"
    torch.save({"x": _Evil(probe)}, tmp_path / "probe.pt")
    torch.load(tmp_path / "probe.pt", weights_only=False)
    assert probe.exists()
    with pytest.raises(ValueError, match=str(path)):
        _load(cls, path)
    assert not marker.exists()


def test_item2_malicious_pickle_never_runs_in_demos_loader(tmp_path) -> None:
    marker = tmp_path / "pwned"
    path = tmp_path / "evil.npz"
    np.savez(
        path,
        format=np.array("dtail.demonstrations"),
        format_version=np.array(1),
        obs=np.array([_Evil(marker)], dtype=object),
    )
    with pytest.raises(ValueError, match=str(path)):
        load_demos(path)
    assert not marker.exists()


def _tiny_sb3(tmp_path: Path) -> Path:
    """A tiny PPO saved by dtail's `save_expert` (no training)."""
    import gymnasium as gym
    from stable_baselines3 import PPO

    from dtail.experts.training import save_expert

    model = PPO("MlpPolicy", gym.make("CartPole-v1"), n_steps=16, batch_size=16, seed=0)
    model.dtail_algo = "ppo"  # type: ignore[attr-defined]
    model.dtail_task = "cartpole"  # type: ignore[attr-defined]
    return save_expert(model, tmp_path / "expert.zip")


def _poison_sb3(blob: bytes, marker: Path, key: str = "observation_space") -> bytes:
    """`blob` (an SB3 zip) whose serialized `key` entry is a pickle that runs code."""
    src = zipfile.ZipFile(io.BytesIO(blob))
    data = json.loads(src.read("data"))
    data[key] = {
        ":type:": "x",
        ":serialized:": base64.b64encode(pickle.dumps(_Evil(marker))).decode(),
    }
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as dst:
        for name in src.namelist():
            dst.writestr(name, json.dumps(data) if name == "data" else src.read(name))
    return out.getvalue()


def test_item2_malicious_pickle_never_runs_in_expert_loader(tmp_path) -> None:
    from stable_baselines3 import PPO

    from dtail.experts import load_expert, vecnormalize_path

    good = _tiny_sb3(tmp_path)
    marker = tmp_path / "pwned"
    bad = tmp_path / "bad.zip"
    bad.write_bytes(_poison_sb3(good.read_bytes(), marker))
    probe = tmp_path / "probe.zip"  # the payload works: SB3's own load runs it
    probe.write_bytes(_poison_sb3(good.read_bytes(), tmp_path / "probe"))
    with pytest.raises(Exception):  # noqa: B017  (SB3 fails after running it)
        PPO.load(probe)
    assert (tmp_path / "probe").exists()
    with pytest.raises(ValueError, match=f"{bad}.*observation_space"):
        load_expert(bad)
    assert not marker.exists()
    # a VecNormalize pickle beside a good zip is unpickled under the allow-list too
    vecnormalize_path(good).write_bytes(pickle.dumps(_Evil(marker)))
    with pytest.raises(ValueError, match="vecnormalize"):
        load_expert(good)
    assert not marker.exists()


def test_item2_malicious_pickle_never_runs_in_finetune_loader(tmp_path) -> None:
    from dtail.baselines import PPOFineTune

    model = PPOFineTune(
        "pendulum",
        "cartpole-continuous",
        seed=0,
        n_envs=1,
        hyperparams={"n_steps": 16, "batch_size": 16},
    )
    path = model.save(tmp_path / "ft.zip")
    marker = tmp_path / "pwned"
    src = zipfile.ZipFile(path)
    evil = tmp_path / "evil.zip"
    with zipfile.ZipFile(evil, "w") as dst:
        dst.writestr("meta.json", src.read("meta.json"))
        dst.writestr("ppo.zip", _poison_sb3(src.read("ppo.zip"), marker, "policy_class"))
    with (
        pytest.warns(UserWarning, match="without a checksum"),
        pytest.raises(ValueError, match=f"{evil}.*policy_class"),
    ):
        PPOFineTune.load(evil)
    assert not marker.exists()
    loaded = PPOFineTune.load(path)  # the intact file still loads
    np.testing.assert_array_equal(
        loaded.predict(np.zeros(3, np.float32), task="pendulum")[0],
        model.predict(np.zeros(3, np.float32), task="pendulum")[0],
    )


# -- item 3: every bit flip is caught -----------------------------------------------------


@pytest.mark.parametrize("which", ["dtail", "gail", "bc"])
def test_item3_bit_flips_never_load_silently(saved, tmp_path, which) -> None:
    cls, data, actions, _ = saved[which]
    rng = np.random.default_rng(11)
    bad = tmp_path / f"{which}.pt"
    for bit in rng.choice(len(data) * 8, size=120, replace=False):
        bad.write_bytes(_flip(data, int(bit)))
        with pytest.raises(ValueError, match=str(bad)):
            _load(cls, bad)
    bad.write_bytes(data)  # the intact bytes load, with the same actions
    np.testing.assert_array_equal(_load(cls, bad).predict(OBS)[0], actions)


def test_item3_header_bit_flips_never_load_silently(saved, tmp_path) -> None:
    data = saved["bc"][1]
    header_end = len(MAGIC) + 4 + int.from_bytes(data[len(MAGIC) : len(MAGIC) + 4], "big")
    bad = tmp_path / "bc.pt"
    for bit in range(header_end * 8):  # every bit of the magic, length and JSON header
        bad.write_bytes(_flip(data, bit))
        with pytest.raises(ValueError, match=str(bad)):
            BC.load(bad)


def test_item3_truncated_checkpoints_never_load(saved, tmp_path) -> None:
    cls, data, _, _ = saved["gail"]
    bad = tmp_path / "gail.pt"
    for n in (0, 5, len(MAGIC) + 2, len(MAGIC) + 40, len(data) // 2, len(data) - 1):
        bad.write_bytes(data[:n])
        with pytest.raises(ValueError, match=str(bad)):
            _load(cls, bad)


def test_item3_old_plain_torch_checkpoints_load_safely_with_a_warning(saved, tmp_path) -> None:
    cls, _, actions, state = saved["dtail"]
    old = tmp_path / "old.pt"
    torch.save(state, old)  # the format of dtail before the checksummed container
    with pytest.warns(UserWarning, match="without a checksum"):
        agent = _load(cls, old)
    np.testing.assert_array_equal(agent.predict(OBS)[0], actions)


# -- item 11: named errors, no temporary paths, no partial state --------------------------


@pytest.mark.parametrize("which", ["dtail", "gail", "bc"])
def test_item11_missing_or_ill_typed_key_names_file_and_key(saved, tmp_path, which) -> None:
    cls, _, _, state = saved[which]
    key = "policy" if cls is BC else "critic"
    path = tmp_path / "ckpt.pt"
    write_checkpoint(path, {k: v for k, v in state.items() if k != key})
    with pytest.raises(ValueError, match=rf"{path}.*key '{key}' is missing"):
        _load(cls, path)
    write_checkpoint(path, {**state, key: 3})
    with pytest.raises(ValueError, match=rf"{path}.*key '{key}' holds a int"):
        _load(cls, path)
    wrong = {k: torch.zeros(2) for k in state[key]}  # right keys, wrong shapes
    write_checkpoint(path, {**state, key: wrong})
    with pytest.raises(ValueError, match=str(path)):
        _load(cls, path)


def test_item11_missing_nested_key_names_file_and_key(saved, tmp_path) -> None:
    cls, _, _, state = saved["dtail"]
    path = tmp_path / "ckpt.pt"
    write_checkpoint(path, {**state, "counters": {"phases": {}}})
    with pytest.raises(ValueError, match=rf"{path}.*key 'iteration' is missing"):
        _load(cls, path)


@pytest.mark.parametrize("which", ["dtail", "bc"])
def test_item11_damaged_demos_inside_a_checkpoint_name_the_pt_file(saved, tmp_path, which):
    cls, _, _, state = saved[which]
    path = tmp_path / "ckpt.pt"
    tasks = [{**state["tasks"][0], "demos": b"PK\x03\x04 damaged"}]
    write_checkpoint(path, {**state, "tasks": tasks})
    with pytest.raises(ValueError, match=rf"{path}.*demonstrations of task 0") as e:
        _load(cls, path)
    assert "demos.npz" not in str(e.value)  # the temporary file is never the one named


def test_item11_damaged_replay_buffer_inside_a_checkpoint_names_the_pt_file(saved, tmp_path):
    cls, _, _, state = saved["gail"]
    path = tmp_path / "ckpt.pt"
    write_checkpoint(path, {**state, "agent_replays": {0: b"DTRB damaged"}})
    with pytest.raises(ValueError, match=rf"{path}.*replay buffer of task 0") as e:
        _load(cls, path)
    assert "buffer.dtrb" not in str(e.value)


def test_item11_failed_loads_leave_no_state_and_touch_no_file(saved, tmp_path) -> None:
    cls, _, _, state = saved["dtail"]
    path = tmp_path / "ckpt.pt"
    write_checkpoint(path, {**state, "policy_optimizer": {"state": {}, "param_groups": []}})
    before = path.read_bytes()
    torch.manual_seed(123)
    rng = torch.get_rng_state()
    with pytest.raises(ValueError, match=str(path)):
        _load(cls, path)
    assert torch.equal(torch.get_rng_state(), rng)  # the constructor's seeding was undone
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ckpt.pt"]


def test_item11_another_agents_checkpoint_is_named(saved, tmp_path) -> None:
    _, data, _, _ = saved["gail"]
    path = tmp_path / "gail.pt"
    path.write_bytes(data)
    with pytest.raises(ValueError, match=r"is a GAIL checkpoint, not a DTAIL-GAN one"):
        DTAILGAN.load(path, verbose=0)
