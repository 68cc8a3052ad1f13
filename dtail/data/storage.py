"""Saving and loading `Demonstrations` as a versioned, checksummed ``.npz`` file.

The layout (format version 1) is described in ``docs/data.md``. In short: every
trajectory's arrays are concatenated, with offsets; the metadata and the per-step infos are
UTF-8 JSON stored as uint8 arrays; a SHA-256 over all of it is stored in the file and
verified on load. Files are written atomically: a temporary file in the same folder is
written, fsynced and renamed over the target, so a crash never leaves a partial file there.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dtail._io import atomic_write
from dtail.data.trajectory import Demonstrations, Domain, Trajectory

__all__ = ["FORMAT_NAME", "FORMAT_VERSION", "demos_from_buffer", "load_demos", "save_demos"]

FORMAT_NAME = "dtail.demonstrations"
"""Value of the ``format`` key: tells a dtail demonstrations file from any other ``.npz``."""
FORMAT_VERSION = 1
"""Version of the layout written by `save_demos`; `load_demos` reads versions <= this."""

_ARRAY_KEYS = (
    "obs",
    "acts",
    "rews",
    "has_rews",
    "offsets",
    "terminal",
    "success",
    "metadata_json",
    "infos_json",
)
"""Keys covered by the checksum, in the order they are hashed."""


def _to_jsonable(value: Any) -> tuple[bool, Any]:
    """(True, JSON-able copy) of an info value, or (False, None) if it can't be one."""
    if value is None or isinstance(value, bool | str):
        return True, value
    if isinstance(value, np.bool_):
        return True, bool(value)
    if isinstance(value, int | np.integer):
        return True, int(value)
    if isinstance(value, float | np.floating):
        v = float(value)
        return (True, v) if math.isfinite(v) else (False, None)
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in "biuf":
            return False, None
        if value.dtype.kind == "f" and not np.all(np.isfinite(value)):
            return False, None
        return True, value.tolist()
    if isinstance(value, list | tuple):
        out = []
        for v in value:
            ok, j = _to_jsonable(v)
            if not ok:
                return False, None
            out.append(j)
        return True, out
    if isinstance(value, Mapping):
        obj = {}
        for k, v in value.items():
            if not isinstance(k, str):
                return False, None
            ok, j = _to_jsonable(v)
            if not ok:
                return False, None
            obj[k] = j
        return True, obj
    return False, None


def _infos_to_json(demos: Demonstrations) -> tuple[list[list[dict[str, Any]]], set[str]]:
    dropped: set[str] = set()
    out: list[list[dict[str, Any]]] = []
    for traj in demos:
        steps = []
        for info in traj.infos:
            kept = {}
            for key, value in info.items():
                ok, j = _to_jsonable(value) if isinstance(key, str) else (False, None)
                if ok:
                    kept[key] = j
                else:
                    dropped.add(str(key))
            steps.append(kept)
        out.append(steps)
    return out, dropped


def _json_bytes(obj: Any) -> NDArray[np.uint8]:
    text = json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return np.frombuffer(text.encode("utf-8"), dtype=np.uint8).copy()


def _checksum(arrays: Mapping[str, NDArray[Any]]) -> str:
    """SHA-256 over each array's name, dtype, shape and bytes, in `_ARRAY_KEYS` order."""
    h = hashlib.sha256()
    for key in _ARRAY_KEYS:
        arr = np.ascontiguousarray(arrays[key])
        h.update(f"{key}|{arr.dtype.str}|{arr.shape}|".encode())
        h.update(arr.tobytes())
    return h.hexdigest()


def _encode(demos: Demonstrations) -> dict[str, NDArray[Any]]:
    trajs = list(demos)
    infos, dropped = _infos_to_json(demos)
    if dropped:
        warnings.warn(
            f"infos keys {sorted(dropped)} hold values that are not JSON-able (or not "
            "finite) in some steps; those values are not saved",
            stacklevel=3,
        )
    metadata = {
        "task": demos.task,
        "domain": demos.domain.to_dict(),
        "expert": demos.expert,
        "seed": demos.seed,
        "env_spec": dict(demos.env_spec),
        "dtail_version": demos.dtail_version,
        "created": demos.created,
        "n_trajectories": len(trajs),
        "obs_dim": demos.obs_dim,
        "act_dim": demos.act_dim,
        "discrete": demos.discrete,
    }
    lengths = np.array([len(t) for t in trajs], dtype=np.int64)
    arrays: dict[str, NDArray[Any]] = {
        "obs": np.concatenate([t.obs for t in trajs]),
        "acts": np.concatenate([t.acts for t in trajs]),
        "rews": np.concatenate(
            [t.rews if t.rews is not None else np.zeros(len(t), np.float32) for t in trajs]
        ),
        "has_rews": np.array([t.rews is not None for t in trajs], dtype=np.bool_),
        "offsets": np.concatenate([np.zeros(1, np.int64), np.cumsum(lengths)]),
        "terminal": np.array([t.terminal for t in trajs], dtype=np.bool_),
        "success": np.array([t.success for t in trajs], dtype=np.bool_),
        "metadata_json": _json_bytes(metadata),
        "infos_json": _json_bytes(infos),
    }
    arrays["format"] = np.array(FORMAT_NAME)
    arrays["format_version"] = np.array(FORMAT_VERSION, dtype=np.int64)
    arrays["checksum"] = np.array(_checksum(arrays))
    return arrays


def save_demos(
    demos: Demonstrations, path: str | os.PathLike[str], *, compress: bool = True
) -> Path:
    """Writes `demos` to `path` (a ``.npz`` file, replaced if it exists), atomically.

    Info values that are not JSON-able (or not finite) are left out, with a warning; numpy
    scalars and numeric arrays are saved as JSON numbers and lists.

    Args:
        demos: the demonstrations.
        path: target file; its folder must exist. The name is used as given.
        compress: deflate the arrays (lossless; smaller files, slower writes).

    Returns:
        The path written.
    """
    if not isinstance(demos, Demonstrations):
        raise TypeError(f"demos must be Demonstrations, got {type(demos).__name__}")
    path = Path(path)
    arrays = _encode(demos)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise FileNotFoundError(f"folder {str(folder)!r} of {str(path)!r} does not exist")
    save = np.savez_compressed if compress else np.savez

    def write(f: Any) -> None:
        buf = io.BytesIO()
        save(buf, **arrays)  # type: ignore[arg-type]
        f.write(_seal(buf.getvalue()))

    return atomic_write(path, write)


_EOCD = b"PK\x05\x06"  # the zip's end-of-central-directory record: 22 bytes + comment
_SEAL = b"dtail-sha256:"
_SEAL_LEN = len(_SEAL) + 64


def _seal(zip_bytes: bytes) -> bytes:
    """`zip_bytes` with a zip comment holding the SHA-256 of every byte before it (the
    comment length field included), so that every flipped bit of the file is detected,
    the zip's own headers and timestamps too."""
    if zip_bytes[-22:-18] != _EOCD or zip_bytes[-2:] != b"\0\0":
        raise AssertionError("numpy wrote an .npz without a plain end record")
    head = zip_bytes[:-2] + _SEAL_LEN.to_bytes(2, "little")
    return head + _SEAL + hashlib.sha256(head).hexdigest().encode()


def _check_seal(data: bytes, name: str) -> None:
    """Verifies the `_seal` of a file; files without a comment (written before dtail
    sealed them) rely on the content checksum alone."""
    end = data.rfind(_EOCD)
    if end < 0 or end + 22 > len(data):
        return  # not a zip at all: `_read_arrays` says what it is
    field = int.from_bytes(data[end + 20 : end + 22], "little")
    trailing = len(data) - end - 22
    if field == 0 and trailing == 0:
        return
    seal = data[end + 22 :]
    if field != trailing or trailing != _SEAL_LEN or not seal.startswith(_SEAL):
        raise _bad(name, "its zip comment is not a dtail checksum: truncated or corrupted")
    actual = hashlib.sha256(data[: end + 22]).hexdigest()
    if seal[len(_SEAL) :] != actual.encode():
        raise _bad(
            name,
            f"file checksum mismatch (stored sha256 {seal[len(_SEAL) : len(_SEAL) + 16]!r}…, "
            f"the file hashes to {actual[:16]}…): the file was modified or corrupted",
        )


def _bad(name: str, why: str) -> ValueError:
    return ValueError(f"{name} is not a readable dtail demonstrations file: {why}")


def _read_arrays(source: io.BytesIO, name: str) -> dict[str, NDArray[Any]]:
    """Every array of the archive; any failure of the zip or ``.npy`` layers (a truncated
    file, a flipped bit in a zip header or an array header: `zipfile.BadZipFile`,
    `RuntimeError` for an "encrypted" flag, `tokenize.TokenError`, `zlib.error`, ...) is a
    `ValueError` naming `name`. Pickled (object) arrays are refused."""
    try:
        loaded = np.load(source, allow_pickle=False)
    except FileNotFoundError:
        raise
    except Exception as e:
        raise _bad(
            name, f"not an .npz archive, or a truncated one ({type(e).__name__}: {e})"
        ) from e
    if not isinstance(loaded, np.lib.npyio.NpzFile):
        raise _bad(name, "it holds a single .npy array, not an .npz archive")
    with loaded:
        keys = set(loaded.files)
        if "format" not in keys:
            raise _bad(name, "no 'format' key, so it was not written by dtail's save_demos")
        try:
            out = {key: loaded[key] for key in loaded.files}
        except Exception as e:  # zip/npy layers of a damaged file raise many types
            raise _bad(name, f"truncated or corrupted ({type(e).__name__}: {e})") from e
    return out


def _str_of(arr: NDArray[Any], key: str, name: str) -> str:
    if arr.shape != () or arr.dtype.kind != "U":
        raise _bad(name, f"{key!r} must be a string, got dtype {arr.dtype} shape {arr.shape}")
    return str(arr[()])


def load_demos(path: str | os.PathLike[str]) -> Demonstrations:
    """Reads demonstrations written by `save_demos`.

    Raises:
        FileNotFoundError: `path` does not exist.
        ValueError: the file is not a dtail demonstrations file (another ``.npz``, a text
            file), is truncated or was modified (checksum mismatch, or any damage to the
            zip or array headers), or was written by a newer dtail with a format version
            this one can't read. The message names `path`.
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no demonstrations file at {str(path)!r}")
    name = repr(str(path))
    try:
        data = path.read_bytes()
    except IsADirectoryError as e:
        raise _bad(name, "it is a folder") from e
    return _load(io.BytesIO(data), name)


def demos_from_buffer(data: bytes, *, source: str) -> Demonstrations:
    """Reads the bytes of a file written by `save_demos` (e.g. kept inside a checkpoint),
    with the checks of `load_demos`; error messages name `source`."""
    return _load(io.BytesIO(data), source)


def _load(source: io.BytesIO, name: str) -> Demonstrations:
    _check_seal(source.getbuffer().tobytes(), name)
    arrays = _read_arrays(source, name)
    fmt = _str_of(arrays["format"], "format", name)
    if fmt != FORMAT_NAME:
        raise _bad(name, f"its format is {fmt!r}, not {FORMAT_NAME!r}")
    if "format_version" not in arrays or arrays["format_version"].shape != ():
        raise _bad(name, "no scalar 'format_version' key")
    version_arr = arrays["format_version"]
    if version_arr.dtype.kind not in "iu":
        raise _bad(name, f"'format_version' must be an integer, got dtype {version_arr.dtype}")
    version = int(version_arr)
    if version > FORMAT_VERSION:
        raise ValueError(
            f"{name} has format version {version}, newer than the {FORMAT_VERSION} "
            "this dtail reads; upgrade dtail to load it"
        )
    if version < 1:
        raise _bad(name, f"unknown format version {version}")
    missing = [key for key in (*_ARRAY_KEYS, "checksum") if key not in arrays]
    if missing:
        raise _bad(name, f"missing keys {missing}")
    stored = _str_of(arrays["checksum"], "checksum", name)
    actual = _checksum(arrays)
    if stored != actual:
        raise _bad(
            name,
            f"checksum mismatch (stored sha256 {stored[:16]}…, contents hash to "
            f"{actual[:16]}…): the file was modified or corrupted",
        )
    try:
        return _decode(arrays)
    except (ValueError, TypeError, KeyError, IndexError, UnicodeDecodeError) as e:
        raise _bad(name, f"inconsistent contents ({type(e).__name__}: {e})") from e


def _decode(arrays: Mapping[str, NDArray[Any]]) -> Demonstrations:
    meta = json.loads(arrays["metadata_json"].tobytes().decode("utf-8"))
    infos = json.loads(arrays["infos_json"].tobytes().decode("utf-8"))
    offsets = arrays["offsets"]
    n = int(meta["n_trajectories"])
    if offsets.shape != (n + 1,) or offsets[0] != 0 or np.any(np.diff(offsets) < 1):
        raise ValueError(f"offsets {offsets.shape} don't describe {n} non-empty trajectories")
    for key, want in (("has_rews", n), ("terminal", n), ("success", n)):
        if arrays[key].shape != (want,):
            raise ValueError(f"{key} has shape {arrays[key].shape}, expected ({want},)")
    total = int(offsets[-1])
    if arrays["acts"].shape[0] != total or arrays["rews"].shape != (total,):
        raise ValueError(f"acts/rews have {arrays['acts'].shape[0]} rows, expected {total}")
    if arrays["obs"].shape[0] != total + n:
        raise ValueError(f"obs has {arrays['obs'].shape[0]} rows, expected {total + n}")
    if len(infos) != n:
        raise ValueError(f"infos hold {len(infos)} trajectories, expected {n}")
    domain = Domain.from_dict(meta["domain"])
    trajs = []
    for i in range(n):
        lo, hi = int(offsets[i]), int(offsets[i + 1])
        trajs.append(
            Trajectory(
                obs=arrays["obs"][lo + i : hi + i + 1],
                acts=arrays["acts"][lo:hi],
                rews=arrays["rews"][lo:hi] if arrays["has_rews"][i] else None,
                infos=tuple(infos[i]),
                terminal=bool(arrays["terminal"][i]),
                task=meta["task"],
                domain=domain,
                success=bool(arrays["success"][i]),
            )
        )
    return Demonstrations(
        tuple(trajs),
        expert=meta["expert"],
        seed=meta["seed"],
        env_spec=meta["env_spec"],
        dtail_version=meta["dtail_version"],
        created=meta["created"],
    )
