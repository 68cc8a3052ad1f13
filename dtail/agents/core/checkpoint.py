"""Generic checkpoint files of the agents: one torch file written atomically, tagged with
the agent's format name and version, holding the demonstrations and Rust buffers as bytes."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

import torch

from dtail._io import atomic_write
from dtail.data import Demonstrations, ReplayBuffer, load_demos, save_demos

__all__ = [
    "buffer_bytes",
    "buffer_from_bytes",
    "demos_bytes",
    "demos_from_bytes",
    "read_checkpoint",
    "write_checkpoint",
]


def write_checkpoint(path: str | os.PathLike[str], state: dict[str, Any]) -> Path:
    """Writes `state` to `path` atomically (temporary file + rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write(path, lambda f: torch.save(state, f))


def read_checkpoint(
    path: str | os.PathLike[str], *, fmt: str, versions: tuple[int, ...], what: str
) -> dict[str, Any]:
    """Reads a checkpoint of format `fmt` (one of `versions`); a missing file raises
    `FileNotFoundError`, anything else that is not such a checkpoint `ValueError`, naming
    the agent type a checkpoint of another agent belongs to."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no {what} checkpoint at {path}")
    try:
        state = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as e:
        raise ValueError(f"{path} is not a readable {what} checkpoint: {e}") from e
    if not isinstance(state, dict) or state.get("format") != fmt:
        other = state.get("format") if isinstance(state, dict) else None
        if isinstance(other, str) and other.startswith("dtail."):
            raise ValueError(
                f"{path} is a {other.removeprefix('dtail.')} checkpoint, not a {what} one: "
                f"load it with {other}.load"
            )
        raise ValueError(f"{path} is not a {what} checkpoint")
    if state.get("format_version") not in versions:
        raise ValueError(
            f"{path} has checkpoint version {state.get('format_version')}, "
            f"this dtail reads {', '.join(map(str, versions))}"
        )
    return state


def demos_bytes(demos: Demonstrations) -> bytes:
    with tempfile.TemporaryDirectory() as tmp:
        return Path(save_demos(demos, Path(tmp) / "demos.npz")).read_bytes()


def demos_from_bytes(data: bytes) -> Demonstrations:
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "demos.npz"
        p.write_bytes(data)
        return load_demos(p)


def buffer_bytes(buf: ReplayBuffer) -> bytes:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "buffer.dtrb"
        buf.save(path)
        return path.read_bytes()


def buffer_from_bytes(data: bytes) -> ReplayBuffer:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "buffer.dtrb"
        path.write_bytes(data)
        return ReplayBuffer.load(path)
