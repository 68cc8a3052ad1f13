"""Hyper-parameters of the PPO baselines: the YAML defaults, overrides and their validation."""

from __future__ import annotations

import copy
import functools
import inspect
import numbers
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import yaml
from stable_baselines3 import PPO

from dtail.experts.settings import ACTIVATION_NAMES, activation_class, linear_schedule

__all__ = [
    "DEFAULT_CONFIG",
    "PPOSettings",
    "load_config",
    "resolve_hyperparams",
]

#: The packaged defaults (``dtail/configs/baseline/ppo_finetune.yaml``).
DEFAULT_CONFIG = "ppo_finetune.yaml"

#: Keys that are not `stable_baselines3.PPO` arguments but are understood here.
_EXTRA_KEYS = frozenset({"policy", "normalize"})
#: PPO arguments that `PPOFineTune` / `train_ppo` set themselves.
_RESERVED_KEYS = frozenset({"env", "seed", "device", "tensorboard_log", "_init_setup_model"})


_VEC_NORMALIZE_KEYS = frozenset(
    {"norm_obs", "norm_reward", "clip_obs", "clip_reward", "gamma", "epsilon"}
)


@functools.cache
def _ppo_arguments() -> frozenset[str]:
    params = inspect.signature(PPO.__init__).parameters
    return frozenset(params) - {"self"} - _RESERVED_KEYS


def load_config(path: str | Path | None = None) -> dict[str, Any]:
    """The baseline config: the packaged ``ppo_finetune.yaml`` or the YAML file ``path``.

    Raises:
        FileNotFoundError: ``path`` does not exist.
        ValueError: the file is not a YAML mapping.
    """
    if path is None:
        text = (resources.files("dtail.configs") / "baseline" / DEFAULT_CONFIG).read_text()
        where = f"dtail/configs/baseline/{DEFAULT_CONFIG}"
    else:
        text = Path(path).read_text()
        where = str(path)
    data = yaml.safe_load(text)
    if not isinstance(data, dict):
        raise ValueError(f"{where} must hold a YAML mapping, got {type(data).__name__}")
    return data


def _schedule(value: Any, key: str) -> Any:
    """A float, a callable, or ``"lin_<float>"`` (linear decay to 0 over a phase)."""
    if isinstance(value, str):
        if value.startswith("lin_"):
            try:
                return linear_schedule(float(value[4:]))
            except ValueError:
                pass
        raise ValueError(f"{key} must be a float or 'lin_<float>', got {value!r}")
    if callable(value):
        return value
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or value < 0:
        raise ValueError(f"{key} must be a non-negative float, got {value!r}")
    return float(value)


def _policy_kwargs(value: Any) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise ValueError(f"policy_kwargs must be a mapping, got {value!r}")
    out = dict(value)
    act = out.get("activation_fn")
    if isinstance(act, str):
        cls = activation_class(act)
        if cls is None:
            raise ValueError(
                f"policy_kwargs.activation_fn {act!r} is unknown; use one of "
                f"{', '.join(sorted(ACTIVATION_NAMES))} or a torch.nn.Module class"
            )
        out["activation_fn"] = cls
    if "net_arch" in out and not isinstance(out["net_arch"], list | dict):
        raise ValueError(f"policy_kwargs.net_arch must be a list or dict, got {out['net_arch']!r}")
    if isinstance(out.get("net_arch"), dict):
        out["net_arch"] = dict(out["net_arch"])
    return out


def _normalize(value: Any) -> dict[str, Any] | None:
    if value is None or value is False:
        return None
    if value is True:
        return {}
    if isinstance(value, Mapping):
        unknown = set(value) - _VEC_NORMALIZE_KEYS
        if unknown:
            raise ValueError(
                f"normalize has unknown keys {sorted(unknown)}; VecNormalize accepts "
                f"{', '.join(sorted(_VEC_NORMALIZE_KEYS))}"
            )
        return dict(value)
    raise ValueError(f"normalize must be a bool or a mapping of VecNormalize kwargs, got {value!r}")


class PPOSettings:
    """Resolved settings: `stable_baselines3.PPO` kwargs, the policy, and normalization.

    Attributes:
        policy: the SB3 policy name or class (``"MlpPolicy"``).
        ppo_kwargs: keyword arguments for ``PPO(policy, env, **ppo_kwargs)``.
        normalize: ``None`` (no normalization) or the `VecNormalize` kwargs.
        raw: the merged, unresolved mapping (JSON/YAML-friendly, kept in checkpoints).
    """

    def __init__(
        self,
        policy: Any,
        ppo_kwargs: dict[str, Any],
        normalize: dict[str, Any] | None,
        raw: dict[str, Any],
    ) -> None:
        self.policy = policy
        self.ppo_kwargs = ppo_kwargs
        self.normalize = normalize
        self.raw = raw


def resolve_hyperparams(
    overrides: Mapping[str, Any] | str | Path | None,
    *,
    defaults: Mapping[str, Any] | None = None,
) -> PPOSettings:
    """Merge ``overrides`` over the default hyper-parameters and validate the result.

    Args:
        overrides: a mapping of PPO keyword arguments (plus ``policy`` and ``normalize``),
            or a path to a YAML file with a ``hyperparams`` mapping (or a bare mapping).
            ``policy_kwargs`` is merged key by key; every other key replaces the default.
        defaults: the base mapping; ``None``: the ``hyperparams`` of the packaged YAML.

    Raises:
        ValueError: an unknown key (the message lists the valid ones) or a bad value.
    """
    base = dict(load_config()["hyperparams"] if defaults is None else defaults)
    if isinstance(overrides, str | Path):
        data = load_config(overrides)
        overrides = data.get("hyperparams", data)
    merged = copy.deepcopy(base)
    extra: Mapping[str, Any] = overrides or {}  # type: ignore[assignment]
    for key, value in dict(extra).items():
        if key == "policy_kwargs" and isinstance(value, Mapping):
            merged["policy_kwargs"] = {**(merged.get("policy_kwargs") or {}), **value}
        else:
            merged[key] = value
    valid = _ppo_arguments() | _EXTRA_KEYS
    reserved = set(merged) & _RESERVED_KEYS
    if reserved:
        raise ValueError(
            f"hyperparams may not set {sorted(reserved)}: they are arguments of the baseline"
        )
    unknown = set(merged) - valid
    if unknown:
        raise ValueError(
            f"unknown PPO hyper-parameters {sorted(unknown)}; valid: {', '.join(sorted(valid))}"
        )
    kwargs = {k: v for k, v in merged.items() if k not in _EXTRA_KEYS}
    for key in ("learning_rate", "clip_range"):
        if key in kwargs:
            kwargs[key] = _schedule(kwargs[key], key)
    if kwargs.get("clip_range_vf") is not None:
        kwargs["clip_range_vf"] = _schedule(kwargs["clip_range_vf"], "clip_range_vf")
    kwargs["policy_kwargs"] = _policy_kwargs(kwargs.get("policy_kwargs"))
    for key in ("n_steps", "batch_size", "n_epochs"):
        v = kwargs.get(key)
        if v is not None and (isinstance(v, bool) or not isinstance(v, numbers.Integral) or v < 1):
            raise ValueError(f"{key} must be a positive int, got {v!r}")
    for key in ("gamma", "gae_lambda"):
        v = kwargs.get(key)
        if v is None:
            continue
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not 0.0 <= float(v) <= 1.0:
            raise ValueError(f"{key} must lie in [0, 1], got {v!r}")
    return PPOSettings(
        policy=merged.get("policy", "MlpPolicy"),
        ppo_kwargs=kwargs,
        normalize=_normalize(merged.get("normalize")),
        raw=merged,
    )
