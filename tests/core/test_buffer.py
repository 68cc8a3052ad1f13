"""dtail.data.ReplayBuffer: semantics against a NumPy ring model, zero-copy views,
determinism, save/load and every bad-input case."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dtail import _rust
from dtail.data import ReplayBuffer, ReplaySample

FIELDS = ("obs", "act", "rew", "next_obs", "done", "episode", "t", "task")


def rows(n: int, obs_dim: int = 3, act_dim: int = 2, start: int = 0) -> dict[str, np.ndarray]:
    i = np.arange(start, start + n)
    return {
        "obs": (i[:, None] * 10 + np.arange(obs_dim)).astype(np.float32),
        "act": (i[:, None] * 100 + np.arange(act_dim)).astype(np.float32),
        "rew": i.astype(np.float32) * 0.5,
        "next_obs": (i[:, None] * 10 + np.arange(obs_dim) + 1).astype(np.float32),
        "done": (i % 7 == 6).astype(np.float32),
        "episode": i // 7,
        "t": i % 7,
        "task": i % 2,
    }


def add(buf: ReplayBuffer, r: dict[str, np.ndarray]) -> None:
    buf.add(
        r["obs"],
        r["act"],
        r["rew"],
        r["next_obs"],
        r["done"],
        episode=r["episode"],
        t=r["t"],
        task=r["task"],
    )


@settings(max_examples=40, deadline=None)
@given(
    capacity=st.integers(1, 40),
    batches=st.lists(st.integers(0, 30), min_size=1, max_size=6),
)
def test_ring_matches_numpy_model(capacity: int, batches: list[int]) -> None:
    buf = ReplayBuffer(capacity, 3, 2, seed=0)
    model: dict[str, list] = {f: [None] * capacity for f in FIELDS}
    pos, length, start = 0, 0, 0
    for n in batches:
        r = rows(n, start=start)
        start += n
        add(buf, r)
        for k in range(n):
            for f in FIELDS:
                model[f][pos] = r[f][k]
            pos = (pos + 1) % capacity
            length = min(length + 1, capacity)
    assert len(buf) == length
    assert buf.pos == pos
    if length == 0:
        assert buf.obs.shape == (0, 3)
        return
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(buf, f), np.array(model[f][:length]))


def test_sampled_rows_are_stored_rows_and_have_every_field() -> None:
    buf = ReplayBuffer(100, 3, 2, seed=1)
    add(buf, rows(100))
    s = buf.sample(64)
    assert isinstance(s, ReplaySample)
    assert s.obs.shape == (64, 3) and s.act.shape == (64, 2) and s.rew.shape == (64,)
    assert s.obs.dtype == np.float32 and s.episode.dtype == np.int64
    i = (s.obs[:, 0] / 10).astype(int)  # row id encoded in obs
    ref = rows(100)
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(s, f), ref[f][i])
    assert len(np.unique(i)) > 30  # actually random


def test_same_seed_same_samples_and_different_seed_differs() -> None:
    a, b, c = (ReplayBuffer(50, 3, 2, seed=s) for s in (7, 7, 8))
    for buf in (a, b, c):
        add(buf, rows(50))
    sa, sb, sc = a.sample(32), b.sample(32), c.sample(32)
    np.testing.assert_array_equal(sa.obs, sb.obs)
    assert not np.array_equal(sa.obs, sc.obs)


def test_sample_by_task() -> None:
    buf = ReplayBuffer(100, 3, 2, seed=0)
    add(buf, rows(100))
    s = buf.sample(200, task=1)
    assert np.all(s.task == 1)
    assert buf.tasks() == [0, 1]
    with pytest.raises(ValueError, match=r"unknown task id 5.*\[0, 1\]"):
        buf.sample(4, task=5)


def test_sample_aligned_exact_and_nearest() -> None:
    buf = ReplayBuffer(100, 3, 2, seed=0)
    add(buf, rows(70))  # t in 0..7
    s = buf.sample_aligned(50, 3)
    assert np.all(s.t == 3)
    s = buf.sample_aligned(20, 100)  # no t = 100: nearest stored is 6
    assert np.all(s.t == 6)
    s = buf.sample_aligned(20, -5)
    assert np.all(s.t == 0)
    s = buf.sample_aligned(30, 4, task=0)
    assert np.all((s.t == 4) & (s.task == 0))
    with pytest.raises(ValueError, match="unknown task id 3"):
        buf.sample_aligned(4, 1, task=3)


def test_nearest_tie_goes_to_smaller_t() -> None:
    buf = ReplayBuffer(10, 1, 1, seed=0)
    buf.add(np.zeros((2, 1)), np.zeros((2, 1)), 0, np.zeros((2, 1)), 0, episode=0, t=[2, 4], task=0)
    assert np.all(buf.sample_aligned(10, 3).t == 2)


def test_views_are_zero_copy_read_only_and_live() -> None:
    buf = ReplayBuffer(4, 3, 2, seed=0)
    add(buf, rows(4))
    obs_before = buf.obs
    rew_before = buf.rew
    assert np.shares_memory(obs_before, buf.obs)
    assert np.shares_memory(buf.episode, buf.t) is False
    with pytest.raises(ValueError):
        obs_before[0, 0] = 1.0
    # full ring: the next add overwrites storage row 0, and the earlier view shows it
    add(buf, rows(1, start=99))
    assert obs_before[0, 0] == 990.0
    assert rew_before[0] == 49.5
    np.testing.assert_array_equal(obs_before, buf.obs)


def test_view_survives_buffer_deletion() -> None:
    buf = ReplayBuffer(8, 3, 2, seed=0)
    add(buf, rows(8))
    v = buf.obs
    del buf
    assert v[7, 0] == 70.0


def test_single_transition_and_scalar_broadcast() -> None:
    buf = ReplayBuffer(5, 3, 2, seed=0)
    buf.add([1, 2, 3], [0.5, 0.5], 1.0, [2, 3, 4], True, episode=3, t=0, task=2)
    buf.add(
        np.ones((2, 3)),
        np.ones((2, 2)),
        [1, 2],
        np.ones((2, 3)),
        [0, 1],
        episode=[4, 4],
        t=[0, 1],
        task=0,
    )
    assert len(buf) == 3
    np.testing.assert_array_equal(buf.obs[0], [1, 2, 3])
    assert buf.done[0] == 1.0 and buf.episode[0] == 3 and buf.task[0] == 2
    np.testing.assert_array_equal(buf.rew, [1, 1, 2])


def test_save_load_round_trip(tmp_path) -> None:
    buf = ReplayBuffer(30, 3, 2, seed=3)
    add(buf, rows(45))
    buf.sample(5)
    path = tmp_path / "buf.dtrb"
    buf.save(path)
    back = ReplayBuffer.load(path)
    assert len(back) == len(buf) and back.pos == buf.pos and back.capacity == 30
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(back, f), getattr(buf, f))
    np.testing.assert_array_equal(back.sample(10).obs, buf.sample(10).obs)  # generator state too
    assert not list(tmp_path.glob("*.tmp-*"))


def test_rng_state_round_trip() -> None:
    buf = ReplayBuffer(30, 3, 2, seed=3)
    add(buf, rows(30))
    state = buf.get_rng_state()
    a = buf.sample(8).obs
    buf.set_rng_state(state)
    np.testing.assert_array_equal(buf.sample(8).obs, a)


def test_load_errors(tmp_path) -> None:
    with pytest.raises(FileNotFoundError):
        ReplayBuffer.load(tmp_path / "missing")
    buf = ReplayBuffer(10, 3, 2, seed=0)
    add(buf, rows(10))
    path = tmp_path / "b"
    buf.save(path)
    data = path.read_bytes()
    (tmp_path / "trunc").write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="truncated"):
        ReplayBuffer.load(tmp_path / "trunc")
    bad = bytearray(data)
    bad[len(bad) // 2] ^= 0xFF
    (tmp_path / "flip").write_bytes(bytes(bad))
    with pytest.raises(ValueError, match="checksum"):
        ReplayBuffer.load(tmp_path / "flip")
    np.save(tmp_path / "foreign.npy", np.zeros(3))
    with pytest.raises(ValueError, match="not a dtail replay buffer"):
        ReplayBuffer.load(tmp_path / "foreign.npy")
    with pytest.raises(OSError):
        buf.save(tmp_path / "no" / "such" / "dir" / "b")


@pytest.mark.parametrize("capacity", [0, -3])
def test_bad_capacity(capacity: int) -> None:
    with pytest.raises(ValueError, match="capacity"):
        ReplayBuffer(capacity, 3, 2, seed=0)


def test_bad_constructor_types() -> None:
    with pytest.raises(TypeError, match="capacity"):
        ReplayBuffer(2.5, 3, 2, seed=0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="seed"):
        ReplayBuffer(3, 3, 2, seed=-1)
    with pytest.raises(ValueError, match="obs_dim"):
        ReplayBuffer(3, 0, 2, seed=0)


def test_bad_adds_name_the_argument() -> None:
    buf = ReplayBuffer(10, 3, 2, seed=0)
    o, a = np.zeros((4, 3)), np.zeros((4, 2))
    with pytest.raises(ValueError, match="obs"):
        buf.add(np.zeros((4, 5)), a, 0, o, 0, episode=0, t=0)
    with pytest.raises(ValueError, match="act"):
        buf.add(o, np.zeros((3, 2)), 0, o, 0, episode=0, t=0)
    with pytest.raises(ValueError, match="next_obs"):
        buf.add(o, a, 0, np.zeros((4, 2)), 0, episode=0, t=0)
    with pytest.raises(ValueError, match="rew"):
        buf.add(o, a, np.zeros(3), o, 0, episode=0, t=0)
    with pytest.raises(ValueError, match="episode"):
        buf.add(o, a, 0, o, 0, episode=np.zeros(2), t=0)
    with pytest.raises(ValueError, match="t must hold whole numbers"):
        buf.add(o, a, 0, o, 0, episode=0, t=0.5)
    with pytest.raises(TypeError, match="obs"):
        buf.add(np.array([["a", "b", "c"]] * 4), a, 0, o, 0, episode=0, t=0)
    assert len(buf) == 0  # nothing half-applied


def test_empty_buffer_and_bad_batch_size() -> None:
    buf = ReplayBuffer(10, 3, 2, seed=0)
    with pytest.raises(ValueError, match="empty"):
        buf.sample(4)
    add(buf, rows(3))
    for bad in (0, -1):
        with pytest.raises(ValueError, match="batch_size"):
            buf.sample(bad)
        with pytest.raises(ValueError, match="batch_size"):
            buf.sample_aligned(bad, 0)


def test_rust_boundary_rejects_wrong_dtype_shape_and_strides() -> None:
    core = _rust.ReplayBuffer(10, 3, 2, 0)
    f32 = np.zeros((2, 3), np.float32)
    a = np.zeros((2, 2), np.float32)
    r = np.zeros(2, np.float32)
    i = np.zeros(2, np.int64)
    with pytest.raises(TypeError, match="obs"):
        core.add(f32.astype(np.float64), a, r, f32, r, i, i, i)
    with pytest.raises(ValueError, match="obs"):
        core.add(np.zeros((2, 4), np.float32), a, r, f32, r, i, i, i)
    wide = np.zeros((2, 6), np.float32)[:, ::2]
    with pytest.raises(ValueError, match="obs must be a C-contiguous"):
        core.add(wide, a, r, f32, r, i, i, i)
    with pytest.raises(TypeError, match="episode"):
        core.add(f32, a, r, f32, r, i.astype(np.float32), i, i)
    with pytest.raises(ValueError, match="unknown field"):
        core.view("nope")
    # the Python layer converts non-contiguous input instead of failing
    buf = ReplayBuffer(10, 3, 2, seed=0)
    buf.add(wide, a, r, f32, r, episode=i, t=i, task=i)
    assert len(buf) == 2
