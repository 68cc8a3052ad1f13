"""Running mean / standard deviation of observations (Welford with parallel merge, in Rust)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dtail import _rust
from dtail._arrays import as_f32

__all__ = ["RunningMeanStd"]


class RunningMeanStd:
    """Mean and population variance of every row seen, per element of `shape`.

    `update` takes a batch `(n, *shape)` (or one row of `shape`); statistics are kept in
    float64 and equal NumPy's `mean(axis=0)` / `var(axis=0)` of everything seen.
    """

    def __init__(self, shape: int | tuple[int, ...] = ()) -> None:
        self.shape: tuple[int, ...] = (shape,) if isinstance(shape, int) else tuple(shape)
        if any((not isinstance(s, int)) or s <= 0 for s in self.shape):
            raise ValueError(f"shape must hold positive ints, got {shape!r}")
        self._dim = math.prod(self.shape)
        self._core = _rust.RunningMeanStd(self._dim)

    @property
    def mean(self) -> NDArray[np.float64]:
        """Mean of everything seen, of `shape`."""
        return self._core.mean.reshape(self.shape)

    @property
    def var(self) -> NDArray[np.float64]:
        """Population variance of everything seen, of `shape`."""
        return self._core.var.reshape(self.shape)

    @property
    def count(self) -> float:
        """Number of rows seen."""
        return self._core.count

    def _rows(self, x: Any, name: str, dtype: Any) -> np.ndarray:
        arr = np.asarray(x, dtype=dtype)
        if arr.shape == self.shape:
            return np.ascontiguousarray(arr.reshape(1, self._dim))
        if arr.shape[1:] != self.shape:
            raise ValueError(f"{name} must have shape (n, *{self.shape}), got {arr.shape}")
        return np.ascontiguousarray(arr.reshape(arr.shape[0], self._dim))

    def update(self, batch: Any) -> None:
        """Adds a batch of rows `(n, *shape)`; NaN or inf raise `ValueError`."""
        rows = self._rows(batch, "batch", np.float64)
        if not np.all(np.isfinite(rows)):
            raise ValueError("batch contains NaN or inf")
        self._core.update(rows)

    def merge(self, other: RunningMeanStd) -> None:
        """Adds another statistics' rows to these (Chan et al.'s parallel formula)."""
        if not isinstance(other, RunningMeanStd):
            raise TypeError(f"other must be a RunningMeanStd, got {type(other).__name__}")
        if other.shape != self.shape:
            raise ValueError(f"cannot merge statistics of shape {other.shape} into {self.shape}")
        self._core.merge(other._core)

    def normalize(self, x: Any, *, epsilon: float = 1e-8, clip: float | None = None) -> np.ndarray:
        """`(x − mean) / sqrt(var + epsilon)` as float32, clipped to ±clip when given."""
        arr = as_f32(x, "x")
        lead = arr.shape[: arr.ndim - len(self.shape)]
        rows = self._rows(arr, "x", np.float32)
        return self._core.normalize(rows, epsilon, clip).reshape(*lead, *self.shape)

    def state_dict(self) -> dict[str, Any]:
        """Plain-Python state for checkpoints."""
        return {
            "shape": list(self.shape),
            "mean": self._core.mean.tolist(),
            "var": self._core.var.tolist(),
            "count": self._core.count,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restores `state_dict()`'s output."""
        if tuple(state["shape"]) != self.shape:
            raise ValueError(f"state has shape {tuple(state['shape'])}, expected {self.shape}")
        self._core.set_state(list(state["mean"]), list(state["var"]), float(state["count"]))

    def __getstate__(self) -> dict[str, Any]:
        return self.state_dict()

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Unpickling (an env worker's copy): the same statistics, bit for bit."""
        self.__init__(tuple(state["shape"]))  # type: ignore[misc]
        self.load_state_dict(state)

    def __repr__(self) -> str:
        return f"RunningMeanStd(shape={self.shape}, count={self.count:g})"
