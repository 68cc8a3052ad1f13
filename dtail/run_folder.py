"""Run folders: one run at a time, one configuration per folder, starting over on request.

Every job that writes a run folder (`dtail`, `collect`, `data_efficiency`) opens it with
`open_run_folder`, which

- takes the folder's lock (`LOCK_NAME`, an OS file lock the kernel drops when its process
  dies, even by SIGKILL): a second run in the folder fails at once with `RunFolderInUse`,
  naming the holder's pid, host and start time; a lock file left by a dead run is taken over
  (and said so), so a killed run can be resumed;
- keeps the composed config's *fingerprint* in the folder's stage record (`RECORD_NAME`,
  entry ``"config"``): a rerun whose settings differ fails with `ConfigMismatch`, naming
  every key that differs and its two values, unless ``resume=false`` asks to start over;
- with ``resume=false``, clears what earlier runs of the job left (its stage record,
  checkpoints, experts, results — the job's `owned` names, nothing else) before it starts;
- with ``extend=true``, accepts a rerun whose only differences are budgets that grew (the
  job's `extendable` keys) and the ``variant`` label: the stages that depend on those
  budgets are dropped from the record, their checkpoints kept, so the job continues those
  rows from their checkpoints to the larger budget.

Keys that do not change a run's results are left out of the fingerprint: `IGNORED_KEYS`
(dotted paths and everything under them) and `IGNORED_NAMES` (a key of that name at any
depth). See docs/reliability.md, "Run folders".
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import errno
import hashlib
import json
import os
import shutil
import socket
import sys
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, BinaryIO

from omegaconf import DictConfig, OmegaConf

from dtail._io import atomic_write

__all__ = [
    "EXTEND_LABELS",
    "IGNORED_KEYS",
    "IGNORED_NAMES",
    "LOCK_NAME",
    "RECORD_FORMAT",
    "RECORD_NAME",
    "ConfigMismatch",
    "RunFolderError",
    "RunFolderInUse",
    "RunLock",
    "StageRecord",
    "config_differences",
    "extend_flag",
    "fingerprint_settings",
    "open_run_folder",
    "resume_flag",
]

#: The stage record of a run folder: finished stages and their results, and ``"config"``.
RECORD_NAME = "stages.json"
#: The lock file of a run folder (it names the run holding it).
LOCK_NAME = ".dtail.lock"
#: The ``"format"`` tag of the ``"config"`` entry of a stage record.
RECORD_FORMAT = "dtail.run/1"

#: Config keys (dotted; everything under them too) that do not change a run's results:
#: where it writes (``output_dir``, ``demos_path``, ``demos.cache_dir`` — demonstrations are
#: cached under names that encode everything they depend on), how it starts
#: (``resume``, ``extend``), how fast it runs (``torch_threads``), Hydra's own and launcher settings
#: (``hydra``), and the thesis-table column a run's numbers are printed in
#: (``table_experiment``).
IGNORED_KEYS: tuple[str, ...] = (
    "output_dir",
    "resume",
    "extend",
    "torch_threads",
    "hydra",
    "demos_path",
    "demos.cache_dir",
    "table_experiment",
)
#: Key names that do not change results at any depth: logging and progress display.
IGNORED_NAMES: tuple[str, ...] = ("verbose", "tensorboard_log", "progress_bar")

#: Keys that may change along with an extension (``extend=true``): labels of a run's rows.
EXTEND_LABELS: tuple[str, ...] = ("variant",)

_CLEARING = "_clearing"  # a record being cleared by resume=false (an interrupted clear)


class RunFolderError(SystemExit):
    """A run folder that cannot be used as asked (the message says why and what to do).

    A `SystemExit`, so the `dtail` command prints the message and exits with status 1."""

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message

    def __str__(self) -> str:
        return self.message


class RunFolderInUse(RunFolderError):
    """Another run holds the folder's lock (`holder`: its pid, host, start time, job)."""

    def __init__(self, message: str, holder: Mapping[str, Any]) -> None:
        super().__init__(message)
        self.holder = dict(holder)


class ConfigMismatch(RunFolderError):
    """The folder holds a run of other settings (`differences`: one line per key)."""

    def __init__(self, message: str, differences: Sequence[str]) -> None:
        super().__init__(message)
        self.differences = list(differences)


# -- the lock ------------------------------------------------------------------------------


def _lock_fd(fd: int) -> bool:
    """Takes an exclusive, non-blocking OS lock on `fd`; False if another holds it."""
    try:
        import fcntl
    except ImportError:  # Windows
        import msvcrt

        try:
            msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)  # type: ignore[attr-defined]
        except OSError:
            return False
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as e:
        if e.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
            return False
        raise
    return True


def _read_holder(fd: int) -> dict[str, Any] | None:
    os.lseek(fd, 0, os.SEEK_SET)
    raw = b""
    while chunk := os.read(fd, 65536):
        raw += chunk
    try:
        holder = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        return None
    return holder if isinstance(holder, dict) else None


def _describe(holder: Mapping[str, Any]) -> str:
    return (
        f"pid {holder.get('pid', '?')} on {holder.get('host', '?')}, "
        f"started {holder.get('started', '?')}"
        + (f" ({holder['job']} job)" if holder.get("job") else "")
    )


class RunLock:
    """The lock of one run folder: ``with RunLock(folder, job="dtail"): ...``.

    The lock is an OS lock (``flock``; ``msvcrt.locking`` on Windows) on `LOCK_NAME` in
    the folder, which the kernel releases when its process ends in any way, SIGKILL
    included. The file records the holder (pid, host, start time, job, command line) for
    the message a second run gets; a file whose lock nobody holds is stale and is taken
    over (`stale` then holds what it recorded)."""

    def __init__(self, folder: str | os.PathLike[str], *, job: str = "") -> None:
        self.folder = Path(folder)
        self.path = self.folder / LOCK_NAME
        self.job = job
        self.stale: dict[str, Any] | None = None
        self._fd: int | None = None

    @property
    def held(self) -> bool:
        """Whether this object holds the lock now."""
        return self._fd is not None

    def acquire(self) -> None:
        """Takes the lock.

        Raises:
            RunFolderInUse: another live process holds it (the message names it).
        """
        if self._fd is not None:
            raise RuntimeError(f"{self.path}: this RunLock already holds the lock")
        for _ in range(20):  # a holder may unlink the file between our open and lock
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o666)
            try:
                if not _lock_fd(fd):
                    holder = self._wait_for_record(fd)
                    raise RunFolderInUse(
                        f"dtail: the run folder {self.folder} is in use by another run: "
                        f"{_describe(holder)} (lock file {self.path}). Wait for it to end, "
                        "stop it, or use another run folder (hydra.run.dir=...).",
                        holder,
                    )
                try:
                    same = os.path.samestat(os.fstat(fd), os.stat(self.path))
                except FileNotFoundError:
                    same = False
                if not same:
                    os.close(fd)
                    continue
            except BaseException:
                with contextlib.suppress(OSError):
                    os.close(fd)
                raise
            previous = _read_holder(fd)
            if previous:
                self.stale = previous
            self._fd = fd
            self._write_record()
            if previous:
                print(
                    f"dtail: taking over the stale lock of {self.folder}: it was left by "
                    f"{_describe(previous)}, which no longer runs",
                    file=sys.stderr,
                )
            return
        raise RunFolderError(f"dtail: could not take the lock {self.path} (it keeps changing)")

    def _wait_for_record(self, fd: int) -> dict[str, Any]:
        # the holder writes its record right after taking the lock: give it a moment
        for _ in range(20):
            holder = _read_holder(fd)
            if holder:
                return holder
            time.sleep(0.05)
        return {"pid": "?", "host": "?", "started": "? (its lock file names no holder)"}

    def _write_record(self) -> None:
        assert self._fd is not None
        now = _dt.datetime.now().astimezone()
        record = {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "started": now.isoformat(timespec="seconds"),
            "started_unix": now.timestamp(),
            "job": self.job,
            "argv": list(sys.argv),
        }
        data = json.dumps(record, indent=2).encode("utf-8")
        os.ftruncate(self._fd, 0)
        os.lseek(self._fd, 0, os.SEEK_SET)
        os.write(self._fd, data)
        with contextlib.suppress(OSError):
            os.fsync(self._fd)

    def release(self) -> None:
        """Releases the lock and removes its file (no-op when not held)."""
        if self._fd is None:
            return
        fd, self._fd = self._fd, None
        with contextlib.suppress(OSError):
            os.unlink(self.path)  # before unlocking: a waiter re-checks the file it locked
        os.close(fd)

    def __enter__(self) -> RunLock:
        self.acquire()
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


# -- the stage record ----------------------------------------------------------------------


class StageRecord:
    """`RECORD_NAME`: finished stages and their results (the resume record), plus the
    ``"config"`` entry holding the run's fingerprint. Every `put` rewrites the file
    atomically."""

    def __init__(self, path: str | os.PathLike[str], data: Mapping[str, Any] | None = None):
        self.path = Path(path)
        self.data: dict[str, Any] = dict(data or {})

    @classmethod
    def read(cls, path: str | os.PathLike[str]) -> StageRecord:
        """The record at `path` (empty when there is no file).

        Raises:
            RunFolderError: the file is not a JSON object (the message names it).
        """
        path = Path(path)
        if not path.exists():
            return cls(path)
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as e:
            raise RunFolderError(
                f"dtail: the stage record {path} is not valid JSON ({e}); start over with "
                "resume=false or use another run folder"
            ) from e
        if not isinstance(data, dict):
            raise RunFolderError(
                f"dtail: the stage record {path} holds a {type(data).__name__}, not an "
                "object; start over with resume=false or use another run folder"
            )
        return cls(path, data)

    def done(self, name: str) -> bool:
        """Whether stage `name` has finished (its result is recorded)."""
        return name in self.data

    def get(self, name: str) -> Any:
        """The recorded result of stage `name`."""
        return self.data[name]

    def put(self, name: str, value: Any) -> None:
        """Records stage `name` as finished with `value` (written to disk at once)."""
        self.data[name] = value
        self._write()

    def replace_all(self, data: Mapping[str, Any]) -> None:
        """Replaces the whole record (written to disk at once)."""
        self.data = dict(data)
        self._write()

    def _write(self) -> None:
        text = json.dumps(self.data, indent=2, default=str)

        def write(f: BinaryIO) -> None:
            f.write(text.encode("utf-8"))

        atomic_write(self.path, write)


# -- the fingerprint -----------------------------------------------------------------------


def _ignored(key: str, extra: Sequence[str]) -> bool:
    if key.rsplit(".", 1)[-1] in IGNORED_NAMES:
        return True
    return any(key == k or key.startswith(k + ".") for k in (*IGNORED_KEYS, *extra))


def _flatten(node: Any, prefix: str, out: dict[str, Any], extra: Sequence[str]) -> None:
    if isinstance(node, Mapping) and node:
        for k, v in node.items():
            key = f"{prefix}.{k}" if prefix else str(k)
            if not _ignored(key, extra):
                _flatten(v, key, out, extra)
    elif prefix:
        out[prefix] = node


def fingerprint_settings(
    cfg: DictConfig | Mapping[str, Any], *, ignore: Sequence[str] = ()
) -> dict[str, Any]:
    """The settings a run's results depend on: `cfg` resolved and flattened to dotted keys
    (lists stay values), without `IGNORED_KEYS` / `IGNORED_NAMES` and the job's own
    `ignore` keys, as JSON values."""
    if isinstance(cfg, DictConfig):
        plain: Any = OmegaConf.to_container(cfg, resolve=True)
    else:
        plain = cfg
    flat: dict[str, Any] = {}
    _flatten(plain, "", flat, tuple(ignore))
    normal = json.loads(json.dumps(flat, sort_keys=True, default=str))
    assert isinstance(normal, dict)
    return normal


def _digest(settings: Mapping[str, Any]) -> str:
    text = json.dumps(settings, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


_ABSENT = object()


def _show(value: Any) -> str:
    if value is _ABSENT:
        return "(absent)"
    text = json.dumps(value)
    return text if len(text) <= 80 else text[:77] + "..."


def config_differences(old: Mapping[str, Any], new: Mapping[str, Any]) -> list[str]:
    """One line ``"key: old → new"`` per key whose value differs (or that only one side
    has), sorted by key."""
    return [f"{key}: {_show(a)} → {_show(b)}" for key, a, b in _differing(old, new)]


def _differing(old: Mapping[str, Any], new: Mapping[str, Any]) -> Iterator[tuple[str, Any, Any]]:
    """(key, old value, new value) per key whose value differs, sorted by key (`_ABSENT`
    for a side without it). A label of `EXTEND_LABELS` that is null on one side and absent
    on the other is no difference: a folder recorded before the job had the label reads as
    unlabelled."""
    for key in sorted(set(old) | set(new)):
        a, b = old.get(key, _ABSENT), new.get(key, _ABSENT)
        if key in EXTEND_LABELS and all(v is None or v is _ABSENT for v in (a, b)):
            continue
        if a != b:
            yield key, a, b


def _flag(cfg: DictConfig | Mapping[str, Any], name: str, default: bool) -> bool:
    value = cfg.get(name, default)
    if value is None:
        return default
    if not isinstance(value, bool):
        raise RunFolderError(f"dtail: {name} must be true or false, got {value!r}")
    return value


def resume_flag(cfg: DictConfig | Mapping[str, Any]) -> bool:
    """The config's ``resume`` (True when absent): False asks to start the folder over.

    Raises:
        RunFolderError: ``resume`` is not a boolean.
    """
    return _flag(cfg, "resume", True)


def extend_flag(cfg: DictConfig | Mapping[str, Any]) -> bool:
    """The config's ``extend`` (False when absent): True lets a finished run folder take a
    larger budget and continue the rows that train to it.

    Raises:
        RunFolderError: ``extend`` is not a boolean.
    """
    return _flag(cfg, "extend", False)


def _extension(
    old: Mapping[str, Any], new: Mapping[str, Any], extendable: Mapping[str, Sequence[str]]
) -> tuple[list[str], list[str]]:
    """(the budgets that grew, the other differences) between two fingerprints, each as
    ``(key, "key: old → new")``; the `EXTEND_LABELS` are left out."""
    grown: list[tuple[str, str]] = []
    other: list[tuple[str, str]] = []
    for key, a, b in _differing(old, new):
        if key in EXTEND_LABELS:
            continue
        line = f"{key}: {_show(a)} → {_show(b)}"
        whole = all(isinstance(v, int) and not isinstance(v, bool) for v in (a, b))
        if key in extendable and whole and b > a:  # type: ignore[operator]
            grown.append((key, line))
        else:
            other.append((key, line))
    return grown, other


# -- opening a folder ----------------------------------------------------------------------


def _owned_paths(folder: Path, owned: Sequence[str]) -> list[Path]:
    found: dict[Path, None] = {}
    for pattern in owned:
        for p in sorted(folder.glob(pattern)):
            found[p] = None
        if not any(c in pattern for c in "*?["):  # and atomic_write's leftovers of it
            for p in sorted(folder.glob(f".{pattern}.*.tmp")):
                found[p] = None
    return list(found)


def _remove(path: Path) -> None:
    if path.is_symlink() or not path.is_dir():
        with contextlib.suppress(FileNotFoundError):
            path.unlink()
    else:
        shutil.rmtree(path)


def _clear(record: StageRecord, folder: Path, owned: Sequence[str]) -> list[str]:
    """Removes the job's files from `folder`: the record is marked first, so that a clear
    cut short is finished by the next run instead of its leftovers being resumed."""
    record.replace_all({_CLEARING: True})
    removed = []
    for p in _owned_paths(folder, owned):
        if p.name == RECORD_NAME and p.parent == folder:
            continue
        _remove(p)
        removed.append(p.name)
    record.replace_all({})
    return removed


@contextlib.contextmanager
def open_run_folder(
    folder: str | os.PathLike[str],
    *,
    job: str,
    cfg: DictConfig | Mapping[str, Any],
    owned: Sequence[str],
    resume: bool = True,
    legacy_config: Callable[[Any], bool] | None = None,
    ignore: Sequence[str] = (),
    extend: bool = False,
    extendable: Mapping[str, Sequence[str]] | None = None,
) -> Iterator[StageRecord]:
    """Opens `folder` for one run of `job` and yields its `StageRecord`, holding the
    folder's lock until the block ends (see the module docstring).

    Args:
        folder: the run folder (created if missing).
        job: the job's name (recorded, and named in messages).
        cfg: the composed config; its `fingerprint_settings` must equal those recorded.
        owned: glob patterns, relative to `folder`, of what the job writes there (its
            checkpoints, experts, results); with ``resume=False`` they are removed, and a
            folder holding any of them but no record is refused.
        resume: False to start over: the job's previous files are removed first.
        legacy_config: for a record written before fingerprints (its ``"config"`` entry
            has no ``"format"``): True if that entry matches this run; the record is then
            upgraded to a fingerprint.
        ignore: more dotted keys this job's results do not depend on (the `dtail` job's
            ``methods``: each method keeps its own stages, so a rerun may add or drop rows).
        extend: True to accept settings that differ from the recorded ones only in budgets
            that grew (keys of `extendable`) and in `EXTEND_LABELS`; the record then takes
            the new settings and loses the stages under `extendable[key]`'s prefixes for
            each grown key (checkpoints are kept, so those rows continue from them).
        extendable: dotted config key (an integer budget) → the stage-record keys whose
            results depend on it (a name ending in ``/`` stands for every key under it).

    Raises:
        RunFolderInUse: another run holds the folder.
        ConfigMismatch: the folder holds a run of other settings (keys named); with
            `extend`, settings that differ in more than grown budgets (those keys named).
        RunFolderError: the record is unreadable, or the folder holds the job's files
            without a record; `extend` together with ``resume=False``.
    """
    if extend and not resume:
        raise RunFolderError(
            "dtail: extend=true continues a run folder and resume=false starts it over; choose one"
        )
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    settings = fingerprint_settings(cfg, ignore=ignore)
    entry = {"format": RECORD_FORMAT, "job": job, "sha256": _digest(settings), "settings": settings}
    with RunLock(folder, job=job):
        path = folder / RECORD_NAME
        try:
            record = StageRecord.read(path)
        except RunFolderError:
            if resume:
                raise
            record = StageRecord(path)  # an unreadable record is cleared below
        if record.data.get(_CLEARING):
            print(f"dtail: finishing an interrupted start-over of {folder}", file=sys.stderr)
            _clear(record, folder, owned)
        elif not resume and (record.data or path.exists() or _owned_paths(folder, owned)):
            removed = _clear(record, folder, owned)
            print(
                f"dtail: resume=false: starting {folder} over (removed "
                f"{', '.join(removed) or 'nothing but the stage record'})",
                file=sys.stderr,
            )
        old = record.data.get("config")
        if old is None:
            leftovers = [p.name for p in _owned_paths(folder, owned) if p.name != RECORD_NAME]
            if record.data or leftovers:
                raise RunFolderError(
                    f"dtail: {folder} holds files of a run whose settings were not recorded "
                    f"({', '.join(leftovers or sorted(record.data))}), e.g. from an older "
                    "dtail; start over with resume=false or use another run folder "
                    "(hydra.run.dir=...)"
                )
            record.put("config", entry)
        elif isinstance(old, dict) and old.get("format") == RECORD_FORMAT:
            differences = config_differences(old.get("settings") or {}, settings)
            if old.get("job") != job:
                differences.insert(0, f"job: {_show(old.get('job'))} → {_show(job)}")
            if differences and extend and old.get("job") == job:
                _extend(record, folder, old.get("settings") or {}, entry, extendable or {})
            elif differences:
                shown = "\n  ".join(differences)
                raise ConfigMismatch(
                    f"dtail: {folder} holds a run of other settings; the keys that differ "
                    f"(recorded → now):\n  {shown}\nRerun with the recorded settings to "
                    "resume it, start over with resume=false (removes its stages and "
                    "checkpoints), or use another run folder (hydra.run.dir=...).",
                    differences,
                )
        elif legacy_config is not None and legacy_config(old):
            print(
                f"dtail: {folder} was recorded by an older dtail (agent settings only); "
                "resuming it and recording the full configuration",
                file=sys.stderr,
            )
            record.put("config", entry)
        else:
            raise ConfigMismatch(
                f"dtail: {folder} holds a run of another configuration (recorded by an older "
                "dtail, so the keys cannot be named); start over with resume=false or use "
                "another run folder (hydra.run.dir=...)",
                ["(unknown)"],
            )
        yield record


def _extend(
    record: StageRecord,
    folder: Path,
    old: Mapping[str, Any],
    entry: Mapping[str, Any],
    extendable: Mapping[str, Sequence[str]],
) -> None:
    """``extend=true``: checks that only budgets grew, then records the new settings and
    drops the stages that depend on the grown budgets (their checkpoints stay)."""
    new = entry["settings"]
    grown, other = _extension(old, new, extendable)
    if other:
        shown = "\n  ".join(line for _, line in other)
        known = ", ".join(sorted(extendable)) or "none in this job"
        raise ConfigMismatch(
            f"dtail: extend=true continues {folder} only with budgets that grew (of "
            f"{known}) and a new {' / '.join(EXTEND_LABELS)}; these keys differ otherwise "
            f"(recorded → now):\n  {shown}\nRerun with the recorded values of these keys, "
            "start over with resume=false, or use another run folder (hydra.run.dir=...).",
            [line for _, line in other],
        )
    names = [p for key, _ in grown for p in extendable[key]]
    dropped = [
        k
        for k in record.data
        if k != "config" and any(k == p or (p.endswith("/") and k.startswith(p)) for p in names)
    ]
    record.replace_all(
        {**{k: v for k, v in record.data.items() if k not in dropped}, "config": dict(entry)}
    )
    if grown:
        print(
            f"dtail: extend=true: {'; '.join(line for _, line in grown)}; dropped the "
            f"recorded stages {', '.join(dropped) or '(none)'}: their rows continue from "
            "their checkpoints",
            file=sys.stderr,
        )
