"""Learner rewards from discriminator logits.

The discriminator returns a logit ℓ with D = σ(ℓ) = P(sample is expert). The learner is
rewarded with `"gail"`: softplus(ℓ) = −log(1 − D) ≥ 0 (every step survived pays: a survival
bias where an episode can end early), `"airl"`: ℓ = log D − log(1 − D) (either sign), or
`"logd"`: log D = −softplus(−ℓ) ≤ 0 (every step costs: a bias to end episodes early).
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
import torch
import torch.nn.functional as F

from dtail import _rust
from dtail._arrays import as_f32

__all__ = ["RewardKind", "from_logits"]

RewardKind = Literal["gail", "airl", "logd"]
_KINDS = ("gail", "airl", "logd")


def from_logits(logits: Any, kind: RewardKind = "gail") -> Any:
    """Rewards for logits: a torch tensor in gives a tensor out, anything else a float32 array.

    Stable for |ℓ| up to 1e4 (and beyond): softplus is computed as max(ℓ, 0) + log1p(e^−|ℓ|).
    """
    if kind not in _KINDS:
        raise ValueError(f"kind must be one of {_KINDS}, got {kind!r}")
    if kind == "logd":  # log σ(ℓ) = −softplus(−ℓ), through the same stable kernel
        return -from_logits(-logits, "gail")
    if isinstance(logits, torch.Tensor):
        if logits.device.type == "cpu" and logits.dtype == torch.float32:
            x = logits.detach().contiguous().numpy()
            return torch.from_numpy(_rust.rewards_from_logits(x, kind))
        return F.softplus(logits) if kind == "gail" else logits.clone()
    return _rust.rewards_from_logits(as_f32(logits, "logits"), kind)


def _reference(logits: np.ndarray, kind: RewardKind = "gail") -> np.ndarray:
    """NumPy reference of `from_logits` (used by the tests)."""
    x = np.asarray(logits, dtype=np.float64)
    if kind == "logd":
        return (-np.logaddexp(0.0, -x)).astype(np.float32)
    return (np.logaddexp(0.0, x) if kind == "gail" else x).astype(np.float32)
