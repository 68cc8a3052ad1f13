"""Observation normalization for padded envs: VecNormalize on the native dims only.

SB3's `VecNormalize` would also normalize the padding (constant 0 → stays 0, harmless) and
the one-hot task id (constant 1 → 0, which erases it). `NativeVecNormalize` keeps the
statistics of the whole padded vector but normalizes only the first ``n_native`` dims.
Statistics are saved as plain arrays (no pickles) by `normalizer_state` and restored by
`restore_normalizer`; `normalize_native` applies saved statistics without an env.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray
from stable_baselines3.common.running_mean_std import RunningMeanStd
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

__all__ = ["NativeVecNormalize", "normalize_native", "normalizer_state", "restore_normalizer"]


class NativeVecNormalize(VecNormalize):
    """`VecNormalize` that leaves observation dims ``n_native:`` (padding, task id) as they are.

    Args:
        venv: the padded vector env.
        n_native: the task's native observation size.
        **kwargs: `VecNormalize` arguments (``norm_obs``, ``norm_reward``, ``clip_obs``…).
    """

    def __init__(self, venv: VecEnv, *, n_native: int, **kwargs: Any) -> None:
        super().__init__(venv, **kwargs)
        self.n_native = int(n_native)

    def _normalize_obs(self, obs: np.ndarray, obs_rms: RunningMeanStd) -> np.ndarray:
        out = np.array(obs, dtype=np.float64, copy=True)
        k = self.n_native
        out[..., :k] = np.clip(
            (out[..., :k] - obs_rms.mean[:k]) / np.sqrt(obs_rms.var[:k] + self.epsilon),
            -self.clip_obs,
            self.clip_obs,
        )
        return out

    def _unnormalize_obs(self, obs: np.ndarray, obs_rms: RunningMeanStd) -> np.ndarray:
        out = np.array(obs, dtype=np.float64, copy=True)
        k = self.n_native
        out[..., :k] = out[..., :k] * np.sqrt(obs_rms.var[:k] + self.epsilon) + obs_rms.mean[:k]
        return out


def _rms_state(rms: RunningMeanStd) -> dict[str, Any]:
    return {
        "mean": np.asarray(rms.mean, dtype=np.float64).tolist(),
        "var": np.asarray(rms.var, dtype=np.float64).tolist(),
        "count": float(rms.count),
    }


def _rms_from(state: dict[str, Any]) -> RunningMeanStd:
    mean = np.asarray(state["mean"], dtype=np.float64)
    rms = RunningMeanStd(shape=mean.shape)
    rms.mean = mean
    rms.var = np.asarray(state["var"], dtype=np.float64)
    rms.count = float(state["count"])
    return rms


def normalizer_state(norm: NativeVecNormalize) -> dict[str, Any]:
    """The statistics and settings of ``norm`` as a JSON-friendly dict."""
    return {
        "n_native": norm.n_native,
        "kwargs": {
            "norm_obs": bool(norm.norm_obs),
            "norm_reward": bool(norm.norm_reward),
            "clip_obs": float(norm.clip_obs),
            "clip_reward": float(norm.clip_reward),
            "gamma": float(norm.gamma),
            "epsilon": float(norm.epsilon),
        },
        "obs_rms": _rms_state(norm.obs_rms),  # type: ignore[arg-type]
        "ret_rms": _rms_state(norm.ret_rms),
    }


def restore_normalizer(venv: VecEnv, state: dict[str, Any]) -> NativeVecNormalize:
    """A `NativeVecNormalize` around ``venv`` with the statistics of ``state``."""
    norm = NativeVecNormalize(venv, n_native=state["n_native"], **state["kwargs"])
    norm.obs_rms = _rms_from(state["obs_rms"])  # type: ignore[assignment]
    norm.ret_rms = _rms_from(state["ret_rms"])
    return norm


def normalize_native(obs: NDArray[np.float32], state: dict[str, Any]) -> NDArray[np.float32]:
    """Normalize padded observation(s) with saved statistics, as `NativeVecNormalize` does."""
    kwargs = state["kwargs"]
    if not kwargs["norm_obs"]:
        return obs
    k = int(state["n_native"])
    mean = np.asarray(state["obs_rms"]["mean"], dtype=np.float64)[:k]
    var = np.asarray(state["obs_rms"]["var"], dtype=np.float64)[:k]
    out = np.array(obs, dtype=np.float64, copy=True)
    out[..., :k] = np.clip(
        (out[..., :k] - mean) / np.sqrt(var + kwargs["epsilon"]),
        -kwargs["clip_obs"],
        kwargs["clip_obs"],
    )
    return out.astype(np.float32)
