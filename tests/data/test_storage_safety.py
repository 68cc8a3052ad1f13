"""Issue 11, item 9 (and 2 for demonstrations): a damaged demonstrations file is always the
documented `ValueError` naming the file, never a RuntimeError, a tokenize.TokenError or a
silently different dataset; pickled arrays never load."""

from __future__ import annotations

import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from dtail.data import Demonstrations, Trajectory, load_demos, save_demos
from dtail.data.storage import demos_from_buffer


def _demos() -> Demonstrations:
    rng = np.random.default_rng(0)
    trajs = [
        Trajectory(
            obs=rng.standard_normal((6 + i, 3)).astype(np.float32),
            acts=rng.uniform(-2, 2, (5 + i, 1)).astype(np.float32),
            rews=np.ones(5 + i, np.float32) if i else None,
            infos=tuple({"success": k == 4 + i} for k in range(5 + i)),
            task="pendulum",
            success=bool(i),
        )
        for i in range(3)
    ]
    return Demonstrations(trajs, expert="scripted", seed=0)


def _same(a: Demonstrations, b: Demonstrations) -> bool:
    if len(a) != len(b) or (a.expert, a.seed, a.task) != (b.expert, b.seed, b.task):
        return False
    for x, y in zip(a, b, strict=True):
        for name in ("obs", "acts", "rews"):
            u, v = getattr(x, name), getattr(y, name)
            if (u is None) != (v is None) or (u is not None and u.tobytes() != v.tobytes()):
                return False
        if (x.infos, x.terminal, x.success) != (y.infos, y.terminal, y.success):
            return False
    return True


def _flip(data: bytes, bit: int) -> bytes:
    out = bytearray(data)
    out[bit // 8] ^= 1 << (bit % 8)
    return bytes(out)


def _load_or_value_error(path: Path) -> Demonstrations | None:
    """The demonstrations, or None where `load_demos` raised a ValueError naming `path`
    (any other exception fails the test)."""
    try:
        return load_demos(path)
    except ValueError as e:
        assert str(path) in str(e)
        return None


@pytest.fixture(scope="module", params=[True, False], ids=["compressed", "stored"])
def saved(request, tmp_path_factory) -> tuple[Demonstrations, bytes, bool]:
    demos = _demos()
    path = save_demos(demos, tmp_path_factory.mktemp("d") / "demos.npz", compress=request.param)
    return demos, Path(path).read_bytes(), request.param


def _offsets(data: bytes, signature: bytes) -> list[int]:
    out, i = [], data.find(signature)
    while i >= 0:
        out.append(i)
        i = data.find(signature, i + 1)
    return out


@pytest.mark.parametrize("where", ["central directory", "local header"])
def test_item9_zip_encrypted_flag_flip_raises_value_error(saved, tmp_path, where) -> None:
    _, data, _ = saved
    bad = tmp_path / "demos.npz"
    signature, flag_at = (b"PK\x01\x02", 8) if where == "central directory" else (b"PK\x03\x04", 6)
    offsets = _offsets(data, signature)
    assert len(offsets) >= 10  # one per array
    for off in offsets:
        (flags,) = struct.unpack_from("<H", data, off + flag_at)
        assert not flags & 1
        bad.write_bytes(_flip(data, (off + flag_at) * 8))  # bit 0: "encrypted"
        assert _load_or_value_error(bad) is None


def test_item9_random_bit_flips_raise_value_error(saved, tmp_path) -> None:
    _, data, _ = saved
    bad = tmp_path / "demos.npz"
    rng = np.random.default_rng(9)
    for bit in rng.choice(len(data) * 8, size=120, replace=False):
        bad.write_bytes(_flip(data, int(bit)))
        assert _load_or_value_error(bad) is None  # the file's seal covers every byte


def test_item9_unsealed_files_of_older_dtail_still_load_and_never_load_damage(tmp_path) -> None:
    demos = _demos()
    old = _unsealed(save_demos(demos, tmp_path / "new.npz").read_bytes())
    path = tmp_path / "old.npz"
    path.write_bytes(old)
    assert _same(load_demos(path), demos)
    rng = np.random.default_rng(3)
    raised = 0
    for bit in rng.choice(len(old) * 8, size=120, replace=False):
        path.write_bytes(_flip(old, int(bit)))
        loaded = _load_or_value_error(path)
        raised += loaded is None
        # the content checksum: a flip that loads hit the zip's bookkeeping (a timestamp,
        # a field zipfile ignores), so the dataset is the same
        assert loaded is None or _same(loaded, demos)
    assert raised >= 60


def _unsealed(data: bytes) -> bytes:
    """The file without its zip comment: the layout dtail wrote before sealing files."""
    end = data.rfind(b"PK\x05\x06")
    return data[: end + 20] + b"\0\0"


def test_item9_every_bit_of_an_npy_header_is_a_value_error(saved, tmp_path):
    demos, data, compressed = saved
    if compressed:
        pytest.skip("the .npy headers are deflated; the stored file exposes them")
    bad = tmp_path / "demos.npz"
    for sealed, blob in ((True, data), (False, _unsealed(data))):
        for start in _offsets(blob, b"\x93NUMPY")[:3]:
            (n,) = struct.unpack_from("<H", blob, start + 8)
            for bit in range(start * 8, (start + 10 + n) * 8):  # magic, version, length, dict
                bad.write_bytes(_flip(blob, bit))
                loaded = _load_or_value_error(bad)  # no TokenError / SyntaxError escapes
                # unsealed: only the zip CRC and the content checksum guard the file
                assert loaded is None or (not sealed and _same(loaded, demos))


def test_item9_truncations_raise_value_error(saved, tmp_path) -> None:
    _, data, _ = saved
    bad = tmp_path / "demos.npz"
    for n in (0, 1, 4, 30, len(data) // 3, len(data) // 2, len(data) - 22, len(data) - 1):
        bad.write_bytes(data[:n])
        assert _load_or_value_error(bad) is None


def test_item2_pickled_arrays_in_demos_never_run(tmp_path) -> None:
    marker = tmp_path / "pwned"

    class Evil:
        def __reduce__(self) -> tuple[Any, ...]:
            return (open, (str(marker), "w"))

    path = tmp_path / "evil.npz"
    np.savez(path, format=np.array("dtail.demonstrations"), obs=np.array([Evil()], dtype=object))
    with pytest.raises(ValueError, match=str(path)):
        load_demos(path)
    assert not marker.exists()


def test_item11_demos_bytes_errors_name_their_source(saved) -> None:
    demos, data, _ = saved
    assert _same(demos_from_buffer(data, source="'run/a.pt' (task 0)"), demos)
    with pytest.raises(ValueError, match=r"'run/a\.pt' \(task 0\)"):
        demos_from_buffer(data[: len(data) // 2], source="'run/a.pt' (task 0)")
    with pytest.raises(ValueError, match=r"'run/a\.pt' \(task 0\)"):
        demos_from_buffer(_flip(data, len(data) * 4), source="'run/a.pt' (task 0)")
