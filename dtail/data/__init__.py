"""Data: transition buffers and normalization over the Rust core; demonstrations.

`Trajectory` / `Demonstrations` are the demonstration types; `save_demos` / `load_demos`
store them as versioned ``.npz`` files; `to_minari` / `from_minari` exchange them with
local Minari datasets (Minari is imported only when those are called).
"""

from dtail.data.buffer import ReplayBuffer, ReplaySample
from dtail.data.minari_io import from_minari, to_minari
from dtail.data.normalization import RunningMeanStd
from dtail.data.storage import load_demos, save_demos
from dtail.data.trajectory import Demonstrations, Domain, Trajectory

__all__ = [
    "Demonstrations",
    "Domain",
    "ReplayBuffer",
    "ReplaySample",
    "RunningMeanStd",
    "Trajectory",
    "from_minari",
    "load_demos",
    "save_demos",
    "to_minari",
]
