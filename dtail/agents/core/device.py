"""Where the agents' torch parts run: `config.device` ("cpu", the default; "cuda",
"cuda:N"; or "auto": CUDA when present, else the CPU).

Rollouts, evaluation and reward labelling take NumPy arrays in and give NumPy arrays back
whatever the device (on the CPU they run in Rust on the parameters' own memory; on a GPU
through torch, inputs moved there and outputs back); the gradient updates run where the
parameters live.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

__all__ = ["DEVICES", "is_device_name", "resolve_device", "tensor"]

DEVICES = ("cpu", "cuda", "cuda:<index>", "auto")
"""What `config.device` accepts."""


def is_device_name(name: Any) -> bool:
    """Whether `name` is a value `config.device` accepts (whatever this machine has)."""
    if not isinstance(name, str):
        return False
    head, _, index = name.partition(":")
    return name in ("cpu", "auto") or (head == "cuda" and (not index or index.isdigit()))


def resolve_device(name: Any) -> torch.device:
    """The torch device of `config.device`; a GPU asked for where none is → `ValueError`."""
    if not is_device_name(name):
        raise ValueError(f"device must be one of {DEVICES}, got {name!r}")
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cpu":
        return torch.device("cpu")
    index = name.partition(":")[2]
    if not torch.cuda.is_available():
        raise ValueError(
            f"device={name!r}, but torch finds no CUDA GPU here (torch.cuda.is_available() is "
            "False); use device='cpu' or 'auto'"
        )
    if index and int(index) >= torch.cuda.device_count():
        raise ValueError(
            f"device={name!r}, but this machine has {torch.cuda.device_count()} CUDA device(s)"
        )
    return torch.device(name)


def tensor(x: np.ndarray, device: torch.device) -> torch.Tensor:
    """`x` as a tensor on `device` (shares `x`'s memory on the CPU)."""
    t = torch.from_numpy(np.ascontiguousarray(x))
    return t if device.type == "cpu" else t.to(device, non_blocking=True)
