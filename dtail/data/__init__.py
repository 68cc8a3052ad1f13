"""Data: transition buffers and normalization over the Rust core; demonstrations."""

from dtail.data.buffer import ReplayBuffer, ReplaySample
from dtail.data.normalization import RunningMeanStd

__all__ = ["ReplayBuffer", "ReplaySample", "RunningMeanStd"]
