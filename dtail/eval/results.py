"""Machine-readable experiment results: one JSON file per run (docs/evaluation.md).

`write_result` writes ``{"format", "experiment", "seed", "seeds", "config", "metrics",
"wall_time_s", "env_steps", "extra", "versions", "machine", "timestamp"}`` atomically (a
temp file in the same folder, then `os.replace`), so a reader never sees half a file and a
failed write leaves the previous file untouched. `read_result` reads it back.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import importlib.metadata
import json
import math
import numbers
import os
import platform
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from dtail._io import atomic_write

__all__ = [
    "RESULT_FORMAT",
    "VERSIONED_PACKAGES",
    "library_versions",
    "machine_info",
    "read_result",
    "to_jsonable",
    "write_result",
]

#: The ``"format"`` tag of files written by `write_result`.
RESULT_FORMAT = "dtail.result/1"

#: Key in ``"versions"`` → distribution names tried, in order.
VERSIONED_PACKAGES: dict[str, tuple[str, ...]] = {
    "dtail": ("dtail",),
    "torch": ("torch",),
    "numpy": ("numpy",),
    "gymnasium": ("gymnasium",),
    "stable_baselines3": ("stable-baselines3", "stable_baselines3"),
    "mujoco": ("mujoco",),
    "metaworld": ("metaworld",),
    "gymnasium_robotics": ("gymnasium-robotics", "gymnasium_robotics"),
}


def library_versions() -> dict[str, str | None]:
    """Installed versions of the libraries results depend on (``None`` when not installed).

    Read with `importlib.metadata` (nothing is imported), plus ``"python"``.
    """
    versions: dict[str, str | None] = {"python": platform.python_version()}
    for key, names in VERSIONED_PACKAGES.items():
        versions[key] = None
        for name in names:
            try:
                versions[key] = importlib.metadata.version(name)
                break
            except importlib.metadata.PackageNotFoundError:
                continue
    return versions


def machine_info() -> dict[str, Any]:
    """The machine a result was measured on: platform, processor, CPUs, torch threads, CUDA."""
    usable: int | None
    try:
        usable = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        usable = os.cpu_count()
    info: dict[str, Any] = {
        "platform": platform.platform(),
        "machine": platform.machine(),
        "processor": platform.processor() or None,
        "cpu_count": os.cpu_count(),
        "cpu_count_usable": usable,
        "python": sys.version.split()[0],
        "torch_threads": None,
        "cuda_available": None,
        "cuda_device": None,
    }
    try:
        import torch
    except ImportError:  # pragma: no cover - torch is a dependency
        return info
    info["torch_threads"] = torch.get_num_threads()
    info["cuda_available"] = bool(torch.cuda.is_available())
    if info["cuda_available"]:
        info["cuda_device"] = torch.cuda.get_device_name(0)
    return info


def to_jsonable(value: Any, *, where: str = "value") -> Any:
    """``value`` as plain JSON types.

    Converts mappings (keys to str), sequences, NumPy scalars and arrays, `pathlib.Path`,
    dataclasses and objects with ``to_dict()`` (e.g. `EvalResult`), OmegaConf configs;
    non-finite floats become ``None`` (strict JSON has no NaN).

    Raises:
        TypeError: a value that cannot be converted; the message names where it sits.
    """
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        as_float = float(value)
        return as_float if math.isfinite(as_float) else None
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist(), where=where)
    if isinstance(value, np.generic):
        return to_jsonable(value.item(), where=where)
    if isinstance(value, Path):
        return str(value)
    if hasattr(value, "to_dict") and callable(value.to_dict):
        return to_jsonable(value.to_dict(), where=where)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return to_jsonable(dataclasses.asdict(value), where=where)
    if type(value).__module__.startswith("omegaconf"):
        from omegaconf import OmegaConf

        return to_jsonable(OmegaConf.to_container(value, resolve=True), where=where)
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v, where=f"{where}.{k}") for k, v in value.items()}
    if isinstance(value, Sequence | set | frozenset) and not isinstance(value, bytes):
        items = sorted(value) if isinstance(value, set | frozenset) else value
        return [to_jsonable(v, where=f"{where}[{i}]") for i, v in enumerate(items)]
    raise TypeError(f"{where}: cannot write {type(value).__name__} {value!r} to JSON")


def _seed_list(seeds: int | Sequence[int]) -> list[int]:
    items: list[Any] = [seeds] if isinstance(seeds, numbers.Integral) else list(seeds)  # type: ignore[arg-type]
    out = []
    for s in items:
        if isinstance(s, bool) or not isinstance(s, numbers.Integral) or s < 0:
            raise ValueError(f"seeds must be ints >= 0, got {seeds!r}")
        out.append(int(s))
    return out


def write_result(
    path: str | os.PathLike[str],
    *,
    experiment: str,
    config: Mapping[str, Any] | Any,
    seeds: int | Sequence[int],
    metrics: Mapping[str, Any],
    wall_time_s: float,
    env_steps: int,
    extra: Mapping[str, Any] | None = None,
) -> Path:
    """Write one experiment result as JSON, atomically.

    For a chapter-5 run, ``metrics`` maps each method name to its entry
    (`dtail.eval.method_summary`, `dtail.eval.source_summary`); `dtail.eval.aggregate` reads
    it. Library versions, the machine and a UTC ISO-8601 timestamp are added.

    Args:
        path: the file to write (parent folders are created).
        experiment: the experiment name (e.g. ``"dtail_pendulum_cartpole"``).
        config: the resolved config (dict, dataclass or OmegaConf).
        seeds: the run's seed(s); one seed is also written as ``"seed"``.
        metrics: every metric of the run (JSON-able after `to_jsonable`).
        wall_time_s: wall-clock seconds of the whole run.
        env_steps: env steps of the whole run.
        extra: anything else worth keeping.

    Returns:
        The path written.

    Raises:
        TypeError: a value that cannot be written as JSON (nothing is written then).
        ValueError: bad seeds, negative wall time or env steps.
    """
    seed_list = _seed_list(seeds)
    if not isinstance(experiment, str) or not experiment:
        raise ValueError(f"experiment must be a non-empty str, got {experiment!r}")
    if not isinstance(wall_time_s, numbers.Real) or not wall_time_s >= 0:
        raise ValueError(f"wall_time_s must be a number >= 0, got {wall_time_s!r}")
    if isinstance(env_steps, bool) or not isinstance(env_steps, numbers.Integral) or env_steps < 0:
        raise ValueError(f"env_steps must be an int >= 0, got {env_steps!r}")
    payload = {
        "format": RESULT_FORMAT,
        "experiment": experiment,
        "seed": seed_list[0] if len(seed_list) == 1 else None,
        "seeds": seed_list,
        "config": to_jsonable(config, where="config"),
        "metrics": to_jsonable(metrics, where="metrics"),
        "wall_time_s": float(wall_time_s),
        "env_steps": int(env_steps),
        "extra": to_jsonable(extra or {}, where="extra"),
        "versions": library_versions(),
        "machine": machine_info(),
        "timestamp": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    }
    text = json.dumps(payload, indent=2, allow_nan=False, ensure_ascii=False) + "\n"
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write(target, lambda f: f.write(text.encode("utf-8")))


def read_result(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a result JSON file (as written by `write_result`, or by hand in that shape).

    Raises:
        FileNotFoundError: no such file.
        ValueError: the file is not valid JSON or not a JSON object.
    """
    target = Path(path)
    try:
        data = json.loads(target.read_text(encoding="utf-8"))
    except json.JSONDecodeError as err:
        raise ValueError(f"{target}: not a valid result file (invalid JSON: {err})") from err
    if not isinstance(data, dict):
        raise ValueError(f"{target}: a result file holds a JSON object, got {type(data).__name__}")
    return data
