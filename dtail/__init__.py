"""dtail: generalizable imitation learning on a Rust core.

The public API is re-exported here; the native module `dtail._rust` is private.
Heavy subpackages (environments, experts, agents) are imported on first use.
"""

from __future__ import annotations

import importlib
from typing import Any

from dtail import _rust, adaptation, data, features, losses, rewards, rl
from dtail.adaptation.schedules import Bernoulli, ForgettingCurve, Never
from dtail.data import ReplayBuffer, ReplaySample, RunningMeanStd
from dtail.features import FeatureLayout, TaskSpec, build_inputs, mlp_forward

__version__ = "0.1.0"

__all__ = [
    "Bernoulli",
    "FeatureLayout",
    "ForgettingCurve",
    "Never",
    "ReplayBuffer",
    "ReplaySample",
    "RunningMeanStd",
    "TaskSpec",
    "__version__",
    "adaptation",
    "build_inputs",
    "data",
    "features",
    "losses",
    "mlp_forward",
    "rewards",
    "rl",
]

_LAZY = ("envs", "experts", "agents", "baselines", "eval")


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return importlib.import_module(f"dtail.{name}")
    raise AttributeError(f"module 'dtail' has no attribute {name!r}")


assert _rust.__version__ == __version__, (_rust.__version__, __version__)
