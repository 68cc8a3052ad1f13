"""Conversion of array-likes at the boundary to the Rust core.

Every public function converts its inputs once, here, to contiguous float32 / int64 NumPy
arrays, and raises errors that name the offending argument.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

F32 = NDArray[np.float32]
I64 = NDArray[np.int64]


def as_f32(x: Any, name: str) -> F32:
    """`x` as a C-contiguous float32 array (copying only when needed)."""
    if isinstance(x, np.ndarray) and x.dtype == np.float32 and x.flags.c_contiguous:
        return x
    try:
        arr = np.asarray(x)
        if arr.dtype.kind not in "biuf":
            raise TypeError(f"{name} must hold numbers, got dtype {arr.dtype}")
        return np.asarray(arr, dtype=np.float32, order="C")
    except (TypeError, ValueError) as e:
        if isinstance(e, TypeError) and str(e).startswith(name):
            raise
        raise TypeError(f"{name} must be an array of numbers: {e}") from e


I64_MIN = -(2**63)
"""Smallest int64."""
I64_MAX = 2**63 - 1
"""Largest int64."""


def _int64_range_error(name: str, value: Any) -> ValueError:
    return ValueError(f"{name} must be an integer in [{I64_MIN}, {I64_MAX}] (int64), got {value}")


def as_i64(x: Any, name: str) -> I64:
    """`x` as a C-contiguous int64 array; floats must hold whole numbers.

    Values outside int64 (Python ints beyond ±2**63, uint64 values above 2**63 − 1, floats
    beyond ±2**63) are a `ValueError` naming `name` and the range: nothing wraps around.
    """
    if isinstance(x, np.ndarray) and x.dtype == np.int64 and x.flags.c_contiguous:
        return x
    try:
        arr = np.asarray(x)
    except OverflowError as e:  # e.g. a list mixing ints beyond uint64 with others
        raise ValueError(f"{name} must hold int64 integers: {e}") from e
    if arr.dtype == object:
        flat = arr.reshape(-1)
        if flat.size and all(isinstance(v, int | np.integer) for v in flat):
            bad = next((int(v) for v in flat if not I64_MIN <= int(v) <= I64_MAX), None)
            if bad is not None:
                raise _int64_range_error(name, bad)
            return np.asarray(flat.astype(np.int64).reshape(arr.shape), order="C")
        raise TypeError(f"{name} must hold integers, got dtype {arr.dtype}")
    if arr.dtype.kind == "f":
        if not np.all(np.isfinite(arr)) or not np.all(arr == np.round(arr)):
            raise ValueError(f"{name} must hold whole numbers, got {arr.dtype} values")
        # 2**63 is exact in every float dtype; I64_MAX is not
        out = (arr < float(I64_MIN)) | (arr >= 2.0**63)
        if np.any(out):
            raise _int64_range_error(name, arr[out].reshape(-1)[0])
    elif arr.dtype.kind == "u":
        if arr.size and int(arr.max()) > I64_MAX:
            raise _int64_range_error(name, int(arr.max()))
    elif arr.dtype.kind not in "bi":
        raise TypeError(f"{name} must hold integers, got dtype {arr.dtype}")
    return np.asarray(arr, dtype=np.int64, order="C")


def as_rows(x: Any, name: str, width: int, *, convert: Any = as_f32) -> Any:
    """`x` as a 2-D `(n, width)` array; a single 1-D row of `width` values becomes n = 1."""
    arr = convert(x, name)
    if arr.ndim == 1 and arr.shape[0] == width:
        arr = arr.reshape(1, width)
    if arr.ndim != 2 or arr.shape[1] != width:
        raise ValueError(f"{name} must have shape (n, {width}), got {arr.shape}")
    return arr


def as_column(x: Any, name: str, n: int, *, convert: Any = as_f32) -> Any:
    """`x` as a 1-D array of `n` values; a scalar is broadcast to all `n` rows."""
    arr = convert(x, name)
    if arr.ndim == 0:
        return np.full(n, arr, dtype=arr.dtype)
    if arr.ndim == 2 and arr.shape[1] == 1:
        arr = arr.reshape(-1)
    if arr.shape != (n,):
        raise ValueError(
            f"{name} must have shape ({n},) to match the other fields, got {arr.shape}"
        )
    return arr


def check_int(x: Any, name: str, *, minimum: int | None = None) -> int:
    """`x` as a Python int (bools rejected), at least `minimum` when given."""
    if isinstance(x, bool) or not isinstance(x, int | np.integer):
        raise TypeError(f"{name} must be an int, got {type(x).__name__}")
    v = int(x)
    if minimum is not None and v < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {v}")
    return v


def check_seed(seed: Any) -> int:
    """A seed as an unsigned 64-bit int."""
    v = check_int(seed, "seed", minimum=0)
    if v >= 2**64:
        raise ValueError(f"seed must be < 2**64, got {v}")
    return v
