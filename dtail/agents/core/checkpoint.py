"""Checkpoint files of the agents and of BC: a container that cannot run code on load and
whose every byte is verified.

A checkpoint (container version 1) is::

    b"DTAIL-CKPT\\n"                 11 magic bytes
    header length                   4 bytes, big-endian unsigned
    header                          canonical JSON (sorted keys, no spaces):
                                    {"container": "dtail.checkpoint", "container_version": 1,
                                     "format": ..., "format_version": ...,
                                     "payload": "torch", "payload_bytes": n,
                                     "payload_sha256": "<64 hex digits>"}
    payload                         n bytes written by `torch.save`

`read_checkpoint` checks the magic, requires the header to be exactly the canonical JSON of
its (validated) fields, checks the payload's length and SHA-256, and only then unpickles it
with ``torch.load(weights_only=True)``: tensors, containers, numbers, strings and numeric
numpy arrays, never an arbitrary class or function. So a flipped bit anywhere in the file is
an error, and a crafted pickle is refused before it can run anything.

Checkpoints of dtail versions before this container (plain ``torch.save`` zip files) still
load, with ``weights_only=True`` too and a warning that they carry no checksum; saving them
again writes the new container. Every error is a `ValueError` (a missing file:
`FileNotFoundError`) whose message names the user's file.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import struct
import tempfile
import warnings
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import torch

from dtail._io import atomic_write
from dtail.data import Demonstrations, ReplayBuffer
from dtail.data.storage import demos_from_buffer, save_demos

__all__ = [
    "CONTAINER_VERSION",
    "MAGIC",
    "buffer_bytes",
    "buffer_from_bytes",
    "checkpoint_error",
    "checkpoint_format",
    "demos_bytes",
    "demos_from_bytes",
    "read_checkpoint",
    "require_keys",
    "restoring",
    "safe_torch_load",
    "write_checkpoint",
]

MAGIC = b"DTAIL-CKPT\n"
"""First bytes of every checkpoint written by `write_checkpoint`."""
CONTAINER_VERSION = 1
"""Version of the container layout (the module docstring); the payload has its own."""
_CONTAINER = "dtail.checkpoint"
_HEADER_KEYS = frozenset(
    {
        "container",
        "container_version",
        "format",
        "format_version",
        "payload",
        "payload_bytes",
        "payload_sha256",
    }
)
_MAX_HEADER = 1 << 16
_LEGACY_MAGIC = b"PK\x03\x04"  # torch.save's zip files (torch >= 1.6)


def _canonical(header: Mapping[str, Any]) -> bytes:
    return json.dumps(header, sort_keys=True, separators=(",", ":"), ensure_ascii=True).encode()


def _numpy_globals() -> list[Any]:
    """What numeric numpy arrays and scalars need to unpickle: array reconstruction, the
    ndarray class, dtypes. None of these runs user code: an object array's items go
    through the same restricted unpickler."""
    core = np._core.multiarray if hasattr(np, "_core") else np.core.multiarray  # type: ignore[attr-defined]
    out: list[Any] = [core._reconstruct, core.scalar, np.ndarray, np.dtype]
    out += [type(np.dtype(c)) for c in "?bBhHiIlLqQefdgFDG"]
    out += [
        (core._reconstruct, "numpy.core.multiarray._reconstruct"),
        (core.scalar, "numpy.core.multiarray.scalar"),
    ]
    return out


def safe_torch_load(source: str | os.PathLike[str] | io.BytesIO) -> Any:
    """``torch.load(source, weights_only=True)`` on the CPU, with numeric numpy arrays
    allowed; any other global in the pickle raises (`pickle.UnpicklingError`)."""
    with torch.serialization.safe_globals(_numpy_globals()):
        return torch.load(source, map_location="cpu", weights_only=True)


def checkpoint_error(path: str | os.PathLike[str], what: str, why: str) -> ValueError:
    """The `ValueError` every loader raises for a damaged or foreign checkpoint."""
    return ValueError(f"{str(path)!r} is not a readable {what} checkpoint: {why}")


def write_checkpoint(
    path: str | os.PathLike[str], state: dict[str, Any], *, fmt: str | None = None
) -> Path:
    """Writes `state` (which holds ``format`` and ``format_version`` entries, unless `fmt`
    is given) to `path` in the container of the module docstring, atomically (temporary
    file + rename: a crash never leaves a partial file or destroys the old one)."""
    path = Path(path)
    fmt = fmt if fmt is not None else state.get("format")
    version = state.get("format_version")
    if not isinstance(fmt, str) or not isinstance(version, int):
        raise ValueError("a checkpoint state needs a str 'format' and an int 'format_version'")
    buf = io.BytesIO()
    torch.save(state, buf)
    payload = buf.getvalue()
    header = _canonical(
        {
            "container": _CONTAINER,
            "container_version": CONTAINER_VERSION,
            "format": fmt,
            "format_version": version,
            "payload": "torch",
            "payload_bytes": len(payload),
            "payload_sha256": hashlib.sha256(payload).hexdigest(),
        }
    )

    def write(f: Any) -> None:
        f.write(MAGIC)
        f.write(struct.pack(">I", len(header)))
        f.write(header)
        f.write(payload)

    path.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write(path, write)


def _other_format(path: Path, fmt: str, other: Any, what: str) -> ValueError:
    if isinstance(other, str) and other.startswith("dtail.") and other != fmt:
        return ValueError(
            f"{str(path)!r} is a {other.removeprefix('dtail.')} checkpoint, not a {what} one: "
            f"load it with {other}.load"
        )
    return checkpoint_error(path, what, f"its format is {other!r}, not {fmt!r}")


def _read_container(path: Path, data: bytes, *, fmt: str, what: str) -> Any:
    bad = lambda why: checkpoint_error(path, what, why)  # noqa: E731
    start = len(MAGIC) + 4
    if len(data) < start:
        raise bad("truncated before the end of its header")
    (n,) = struct.unpack(">I", data[len(MAGIC) : start])
    if n > _MAX_HEADER or start + n > len(data):
        raise bad(f"header length {n} is impossible (file of {len(data)} bytes): corrupted")
    raw = data[start : start + n]
    try:
        header = json.loads(raw.decode("ascii"))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise bad(f"its header is not JSON ({e}): corrupted") from e
    if not isinstance(header, dict) or set(header) != _HEADER_KEYS:
        raise bad("its header does not have the expected keys: corrupted")
    if _canonical(header) != raw:
        raise bad("its header is not in canonical form: corrupted")
    if header["container"] != _CONTAINER or header["container_version"] != CONTAINER_VERSION:
        raise bad(
            f"container {header['container']!r} version {header['container_version']!r}; "
            f"this dtail reads {_CONTAINER!r} version {CONTAINER_VERSION}"
        )
    if header["payload"] != "torch":
        raise bad(f"unknown payload type {header['payload']!r}")
    if header["format"] != fmt:
        raise _other_format(path, fmt, header["format"], what)
    payload = data[start + n :]
    if header["payload_bytes"] != len(payload):
        raise bad(
            f"the header announces {header['payload_bytes']!r} payload bytes, the file holds "
            f"{len(payload)}: truncated or corrupted"
        )
    actual = hashlib.sha256(payload).hexdigest()
    if header["payload_sha256"] != actual:
        raise bad(
            f"checksum mismatch (stored sha256 {str(header['payload_sha256'])[:16]}…, contents "
            f"hash to {actual[:16]}…): the file was modified or corrupted"
        )
    state = safe_torch_load(io.BytesIO(payload))
    if isinstance(state, dict) and state.get("format_version") != header["format_version"]:
        raise bad(
            f"its header says format version {header['format_version']!r}, its payload "
            f"{state.get('format_version')!r}: corrupted"
        )
    return state


def checkpoint_format(path: str | os.PathLike[str]) -> str:
    """The format named in the header of the checkpoint at `path` (e.g. ``"dtail.TAILGAN"``),
    read without loading or verifying the payload (`read_checkpoint` does that).

    Raises:
        FileNotFoundError: no file at `path`.
        ValueError: a file without a dtail checkpoint header (an older dtail's, or
            another program's: an SB3 model zip, say), or a damaged header; named.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no checkpoint at {str(path)!r}")
    with path.open("rb") as f:
        head = f.read(len(MAGIC) + 4)
        if not head.startswith(MAGIC) or len(head) < len(MAGIC) + 4:
            zipped = head.startswith(_LEGACY_MAGIC)
            raise ValueError(
                f"{str(path)!r} has no dtail checkpoint header"
                + (
                    ": a zip file, so an SB3 model (dtail.experts.load_expert) or a checkpoint "
                    "of an older dtail (load it with its class's load and save it again)"
                    if zipped
                    else ""
                )
            )
        (n,) = struct.unpack(">I", head[len(MAGIC) :])
        raw = f.read(n) if n <= _MAX_HEADER else b""
    try:
        header = json.loads(raw.decode("ascii"))
        fmt = header["format"]
    except (UnicodeDecodeError, json.JSONDecodeError, KeyError, TypeError) as e:
        raise checkpoint_error(path, "dtail", f"its header is damaged ({e})") from e
    if not isinstance(fmt, str):
        raise checkpoint_error(path, "dtail", f"its header names the format {fmt!r}")
    return fmt


def read_checkpoint(
    path: str | os.PathLike[str], *, fmt: str, versions: tuple[int, ...], what: str
) -> dict[str, Any]:
    """Reads and verifies a checkpoint of format `fmt` (one of `versions`).

    Raises:
        FileNotFoundError: no file at `path`.
        ValueError: anything else that is not an intact such checkpoint: another file, a
            damaged one (checksum, length, header), one whose pickle holds anything but
            tensors, containers, numbers, strings and numeric arrays, a checkpoint of
            another agent type (named in the message) or of another version. The message
            names `path`.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no {what} checkpoint at {str(path)!r}")
    data = path.read_bytes()
    try:
        if data.startswith(MAGIC):
            state = _read_container(path, data, fmt=fmt, what=what)
        elif data.startswith(_LEGACY_MAGIC):
            state = safe_torch_load(io.BytesIO(data))
            warnings.warn(
                f"{str(path)!r} is a checkpoint of an older dtail without a checksum; it was "
                "loaded safely (weights only) but its integrity cannot be verified: save it "
                "again to write the checksummed format",
                stacklevel=3,
            )
        else:
            raise checkpoint_error(path, what, "it does not start with a dtail checkpoint header")
    except ValueError:
        raise
    except Exception as e:  # unpickling refused or failed: never a raw traceback
        raise checkpoint_error(path, what, f"{type(e).__name__}: {e}") from e
    if not isinstance(state, dict):
        raise checkpoint_error(path, what, f"it holds a {type(state).__name__}, not a dict")
    if state.get("format") != fmt:
        raise _other_format(path, fmt, state.get("format"), what)
    if state.get("format_version") not in versions:
        raise ValueError(
            f"{str(path)!r} has checkpoint version {state.get('format_version')!r}, "
            f"this dtail reads {', '.join(map(str, versions))}"
        )
    return state


def require_keys(
    state: Mapping[str, Any],
    keys: Mapping[str, type | tuple[type, ...]],
    *,
    path: str | os.PathLike[str],
    what: str,
) -> None:
    """Raises a `ValueError` naming `path` and the key if one of `keys` is missing from
    `state` or holds a value not of its type."""
    for key, kind in keys.items():
        if key not in state:
            raise checkpoint_error(path, what, f"key {key!r} is missing")
        if not isinstance(state[key], kind):
            kinds = (kind,) if isinstance(kind, type) else kind
            names = " | ".join(k.__name__ for k in kinds)
            raise checkpoint_error(
                path, what, f"key {key!r} holds a {type(state[key]).__name__}, not {names}"
            )


@contextmanager
def restoring(path: str | os.PathLike[str], what: str) -> Iterator[None]:
    """Turns a missing key, a bad type or a shape mismatch while restoring a checkpoint
    into a `ValueError` naming `path` (and the key)."""
    try:
        yield
    except KeyError as e:
        raise checkpoint_error(path, what, f"key {e.args[0]!r} is missing") from e
    except (TypeError, RuntimeError, IndexError, AttributeError) as e:
        raise checkpoint_error(path, what, f"{type(e).__name__}: {e}") from e
    except ValueError as e:
        if str(path) in str(e):
            raise
        raise checkpoint_error(path, what, str(e)) from e


def demos_bytes(demos: Demonstrations) -> bytes:
    """The bytes of `demos` as `save_demos` writes them."""
    with tempfile.TemporaryDirectory() as tmp:
        return Path(save_demos(demos, Path(tmp) / "demos.npz")).read_bytes()


def demos_from_bytes(data: bytes, *, source: str = "<bytes>") -> Demonstrations:
    """Demonstrations from `demos_bytes`; errors name `source` (e.g. the checkpoint)."""
    if not isinstance(data, bytes):
        raise ValueError(f"{source}: demonstrations must be bytes, got {type(data).__name__}")
    return demos_from_buffer(data, source=source)


def buffer_bytes(buf: ReplayBuffer) -> bytes:
    """The bytes of `buf` as `ReplayBuffer.save` writes them."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "buffer.dtrb"
        buf.save(path)
        return path.read_bytes()


def buffer_from_bytes(data: bytes, *, source: str = "<bytes>") -> ReplayBuffer:
    """A buffer from `buffer_bytes`; errors are `ValueError` naming `source` (the bytes
    go through a temporary file, whose name never appears in a message)."""
    if not isinstance(data, bytes):
        raise ValueError(f"{source}: a replay buffer must be bytes, got {type(data).__name__}")
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "buffer.dtrb"
        path.write_bytes(data)
        try:
            return ReplayBuffer.load(path)
        except Exception as e:
            why = str(e).replace(str(path), "<replay buffer>")
            raise ValueError(f"{source}: damaged replay buffer ({type(e).__name__}: {why})") from e
