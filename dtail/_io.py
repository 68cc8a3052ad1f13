"""Crash-safe file writes, shared by everything dtail saves (demonstrations, results,
checkpoints, run records)."""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

__all__ = ["atomic_write", "current_umask"]


def current_umask() -> int:
    """The process's file-creation mask (e.g. ``0o022``).

    Read from ``/proc/self/status`` where the kernel reports it (Linux ≥ 4.7), which leaves
    the mask untouched; elsewhere it is read by setting and restoring it."""
    with (
        contextlib.suppress(OSError, ValueError),
        open("/proc/self/status", encoding="ascii", errors="replace") as f,
    ):
        for line in f:
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write(path: str | os.PathLike[str], write: Callable[[BinaryIO], object]) -> Path:
    """Writes `path` through `write(file)` so that a crash, an exception or Ctrl-C never
    leaves a partial file there: a temporary file in the same folder is written, fsynced
    and renamed over `path`, then the folder is fsynced; on failure the temporary file is
    removed and the old `path`, if any, is untouched. The folder must exist.

    Permissions: a new file gets ``0o666`` less the user's umask (``0o644`` under the usual
    ``0o022``), as `open` would give it; a file that already exists keeps its permission
    bits."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    try:
        mode = stat.S_IMODE(os.stat(path).st_mode)
    except OSError:
        mode = 0o666 & ~current_umask()
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            if hasattr(os, "fchmod"):  # mkstemp creates 0o600 whatever the umask
                os.fchmod(f.fileno(), mode)
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    with contextlib.suppress(OSError):  # make the rename durable (best effort)
        dir_fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(dir_fd)
        finally:
            os.close(dir_fd)
    return path
