"""save_demos / load_demos: bit-exact round trips, atomic writes, clear load errors."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from dtail.data import Demonstrations, Domain, Trajectory, load_demos, save_demos
from dtail.data import storage as storage_mod


def make_demos(n: int = 3, *, discrete: bool = False, seed: int = 0) -> Demonstrations:
    rng = np.random.default_rng(seed)
    trajs = []
    for i in range(n):
        T = 4 + i
        trajs.append(
            Trajectory(
                obs=rng.normal(size=(T + 1, 3)),
                acts=rng.integers(0, 4, size=T) if discrete else rng.normal(size=(T, 2)),
                rews=rng.normal(size=T) if i != 1 else None,
                infos=tuple(
                    {"success": k == T - 1, "is_success": np.bool_(k > 1), "dist": np.float32(k)}
                    for k in range(T)
                ),
                terminal=i == 0,
                task="door",
                domain=Domain("slippery", {"geom_friction": {"door": [4, 4, 4]}}),
                success=i != 2,
            )
        )
    return Demonstrations(
        trajs, expert="human", seed=3, env_spec={"horizon": 200, "env_id": "AdroitHandDoor-v1"}
    )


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
        assert (ta.terminal, ta.success, ta.task) == (tb.terminal, tb.success, tb.task)


def test_round_trip_preserves_everything(tmp_path: Path) -> None:
    demos = make_demos()
    out = save_demos(demos, tmp_path / "demos.npz")
    assert out == tmp_path / "demos.npz"
    back = load_demos(out)
    assert_same(demos, back)
    assert back[0].infos[-1] == {"success": True, "is_success": True, "dist": 3.0}
    assert back[0].infos[0]["success"] is False
    assert back.domain.overrides["geom_friction"]["door"] == (4.0, 4.0, 4.0)


def test_round_trip_discrete_uncompressed(tmp_path: Path) -> None:
    demos = make_demos(discrete=True)
    back = load_demos(save_demos(demos, tmp_path / "d.npz", compress=False))
    assert_same(demos, back)
    assert back.discrete and back[0].acts.dtype == np.int64


def test_non_json_infos_are_dropped_with_a_warning(tmp_path: Path) -> None:
    traj = Trajectory(
        obs=np.zeros((3, 1)),
        acts=np.zeros((2, 1)),
        infos=({"success": 1, "obj": object()}, {"success": 0.5, "arr": np.arange(2)}),
        task="t",
    )
    with pytest.warns(UserWarning, match=r"\['obj'\]"):
        path = save_demos(Demonstrations([traj], expert="e"), tmp_path / "x.npz")
    back = load_demos(path)
    assert back[0].infos == ({"success": 1}, {"success": 0.5, "arr": [0, 1]})


# A trajectory strategy: any finite float32 bits (subnormals, -0.0, extremes).
finite_f32 = st.floats(width=32, allow_nan=False, allow_infinity=False)


@st.composite
def demonstrations(draw: st.DrawFn) -> Demonstrations:
    d_s = draw(st.integers(1, 4))
    d_a = draw(st.integers(1, 3))
    discrete = draw(st.booleans())
    trajs = []
    for _ in range(draw(st.integers(1, 3))):
        T = draw(st.integers(1, 6))
        obs = draw(hnp.arrays(np.float32, (T + 1, d_s), elements=finite_f32))
        if discrete:
            acts = draw(hnp.arrays(np.int64, (T,), elements=st.integers(0, 2**40)))
        else:
            acts = draw(hnp.arrays(np.float32, (T, d_a), elements=finite_f32))
        rews = draw(st.none() | hnp.arrays(np.float32, (T,), elements=finite_f32))
        infos = draw(
            st.just(()) | st.tuples(*[st.fixed_dictionaries({"success": st.booleans()})] * T)
        )
        trajs.append(
            Trajectory(
                obs=obs,
                acts=acts,
                rews=rews,
                infos=infos,
                terminal=draw(st.booleans()),
                task="pendulum",
                success=draw(st.booleans()),
            )
        )
    return Demonstrations(
        trajs, expert="scripted", seed=draw(st.none() | st.integers(0, 2**63)), env_spec={}
    )


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(demos=demonstrations(), compress=st.booleans())
def test_round_trip_is_bit_exact(demos: Demonstrations, compress: bool) -> None:
    with tempfile.TemporaryDirectory() as folder:
        back = load_demos(save_demos(demos, Path(folder) / "d.npz", compress=compress))
    assert_same(demos, back)
    for ta, tb in zip(demos, back, strict=True):
        assert ta.infos == tb.infos


# -- atomic writes -----------------------------------------------------------------------


@pytest.mark.parametrize("exc", [KeyboardInterrupt(), OSError("disk full")])
def test_interrupted_save_leaves_no_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, exc: BaseException
) -> None:
    def explode(f, **arrays):  # type: ignore[no-untyped-def]
        f.write(b"PK\x03\x04 half an archive")
        raise exc

    monkeypatch.setattr(np, "savez_compressed", explode)
    with pytest.raises(type(exc)):
        save_demos(make_demos(), tmp_path / "demos.npz")
    assert list(tmp_path.iterdir()) == [], "no target and no temp file may remain"


def test_interrupted_overwrite_keeps_the_old_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = save_demos(make_demos(seed=1), tmp_path / "demos.npz")
    before = path.read_bytes()

    def explode(f, **arrays):  # type: ignore[no-untyped-def]
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savez_compressed", explode)
    with pytest.raises(KeyboardInterrupt):
        save_demos(make_demos(seed=2), path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["demos.npz"]


def test_save_fsyncs_before_rename(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    events: list[str] = []
    real_fsync, real_replace = os.fsync, os.replace
    monkeypatch.setattr(os, "fsync", lambda fd: (events.append("fsync"), real_fsync(fd))[1])
    monkeypatch.setattr(
        os, "replace", lambda a, b: (events.append("replace"), real_replace(a, b))[1]
    )
    save_demos(make_demos(), tmp_path / "d.npz")
    assert events[:2] == ["fsync", "replace"]


def test_save_needs_an_existing_folder(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="does not exist"):
        save_demos(make_demos(), tmp_path / "missing" / "d.npz")


# -- load errors -------------------------------------------------------------------------


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        load_demos(tmp_path / "nope.npz")


@pytest.mark.parametrize("keep", [0.1, 0.5, 0.9, 0.999])
def test_truncated_file(tmp_path: Path, keep: float) -> None:
    path = save_demos(make_demos(), tmp_path / "d.npz")
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * keep)])
    with pytest.raises(ValueError, match="not a readable dtail demonstrations file"):
        load_demos(path)


@pytest.mark.parametrize("compress", [True, False])
def test_flipped_byte_is_detected(tmp_path: Path, compress: bool) -> None:
    path = save_demos(make_demos(), tmp_path / "d.npz", compress=compress)
    data = bytearray(path.read_bytes())
    data[len(data) // 3] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(ValueError, match="not a readable dtail demonstrations file"):
        load_demos(path)


def _rewrite(path: Path, **changes: np.ndarray) -> None:
    with np.load(path, allow_pickle=False) as f:
        arrays = {k: f[k] for k in f.files}
    arrays.update(changes)
    with open(path, "wb") as out:
        np.savez(out, **arrays)


def test_tampered_array_fails_the_checksum(tmp_path: Path) -> None:
    path = save_demos(make_demos(), tmp_path / "d.npz")
    with np.load(path) as f:
        obs = f["obs"].copy()
    obs[0, 0] += 1.0
    _rewrite(path, obs=obs)
    with pytest.raises(ValueError, match="checksum mismatch"):
        load_demos(path)


def test_tampered_metadata_fails_the_checksum(tmp_path: Path) -> None:
    path = save_demos(make_demos(), tmp_path / "d.npz")
    with np.load(path) as f:
        meta = json.loads(f["metadata_json"].tobytes())
    meta["expert"] = "ppo"
    _rewrite(path, metadata_json=np.frombuffer(json.dumps(meta).encode(), np.uint8))
    with pytest.raises(ValueError, match="checksum mismatch"):
        load_demos(path)


def test_newer_version_is_refused(tmp_path: Path) -> None:
    path = save_demos(make_demos(), tmp_path / "d.npz")
    _rewrite(path, format_version=np.array(storage_mod.FORMAT_VERSION + 1))
    with pytest.raises(ValueError, match="newer than the 1 this dtail reads; upgrade dtail"):
        load_demos(path)


def test_foreign_npz(tmp_path: Path) -> None:
    path = tmp_path / "random.npz"
    np.savez(path, obs=np.random.default_rng(0).normal(size=(5, 3)))
    with pytest.raises(ValueError, match="no 'format' key"):
        load_demos(path)
    np.savez(path, format=np.array("someone.else"))
    with pytest.raises(ValueError, match=r"its format is 'someone\.else'"):
        load_demos(path)


def test_text_and_npy_files(tmp_path: Path) -> None:
    text = tmp_path / "notes.npz"
    text.write_text("these are not demonstrations\n")
    with pytest.raises(ValueError, match=r"not an \.npz archive"):
        load_demos(text)
    npy = tmp_path / "array.npy"
    np.save(npy, np.zeros(3))
    with pytest.raises(ValueError, match=r"single \.npy array"):
        load_demos(npy)
    empty = tmp_path / "empty.npz"
    empty.write_bytes(b"")
    with pytest.raises(ValueError, match="not a readable dtail demonstrations file"):
        load_demos(empty)


def test_missing_key_is_reported(tmp_path: Path) -> None:
    path = save_demos(make_demos(), tmp_path / "d.npz")
    with np.load(path) as f:
        arrays = {k: f[k] for k in f.files if k != "success"}
    with open(path, "wb") as out:
        np.savez(out, **arrays)
    with pytest.raises(ValueError, match=r"missing keys \['success'\]"):
        load_demos(path)
