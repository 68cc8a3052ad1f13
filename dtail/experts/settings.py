"""Tuned expert settings per task, read from ``dtail/configs/expert/tuned/<algo>.yaml``.

Each file has a ``default`` entry and a ``tasks`` table. `tuned_settings` looks up a task,
then the task a variant derives from (``door-friction4`` → ``door``), then ``default``, and
returns a fresh `TunedSettings` (callers may change it freely).

Hyper-parameter values are YAML, with two conventions from rl-baselines3-zoo:

- ``"lin_<x>"`` (for ``learning_rate``, ``clip_range``…) is a linear decay from ``x`` at the
  start of training to 0 at its end (`linear_schedule`);
- ``policy_kwargs.activation_fn`` is the name of a ``torch.nn`` activation (``tanh``,
  ``relu``, ``elu``, ``leaky_relu``, ``gelu``, ``silu``).
"""

from __future__ import annotations

import copy
import functools
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = [
    "RL_ALGOS",
    "TunedSettings",
    "linear_schedule",
    "resolve_hyperparams",
    "tuned_dir",
    "tuned_settings",
]

#: RL algorithms `dtail.experts.train_expert` accepts.
RL_ALGOS: tuple[str, ...] = ("ppo", "trpo", "sac")

ACTIVATION_NAMES: tuple[str, ...] = ("tanh", "relu", "elu", "leaky_relu", "gelu", "silu")
_SETTING_KEYS = frozenset({"total_timesteps", "n_envs", "normalize", "policy", "hyperparams"})


def tuned_dir() -> Path:
    """The folder of the tuned-settings files (``dtail/configs/expert/tuned``)."""
    return Path(__file__).resolve().parent.parent / "configs" / "expert" / "tuned"


@dataclass
class TunedSettings:
    """How to train an expert for one task with one algorithm.

    Attributes:
        algo: ``"ppo"``, ``"trpo"`` or ``"sac"``.
        task: the task these settings were looked up for.
        source: which entry of the file they came from (``"tasks.cartpole"``, ``"default"``).
        total_timesteps: the training budget in env steps.
        n_envs: env copies in the training ``DummyVecEnv``.
        normalize: ``None`` (no `VecNormalize`) or its keyword arguments
            (``{"norm_obs": True, "norm_reward": False}``).
        policy: the SB3 policy name, e.g. ``"MlpPolicy"``.
        hyperparams: keyword arguments of the algorithm, as written in the file (``"lin_x"``
            strings and activation names unresolved; see `resolve_hyperparams`).
    """

    algo: str
    task: str
    source: str
    total_timesteps: int
    n_envs: int = 1
    normalize: dict[str, Any] | None = None
    policy: str = "MlpPolicy"
    hyperparams: dict[str, Any] = field(default_factory=dict)


@functools.cache
def tuned_file(algo: str, *, required: str = "default") -> dict[str, Any]:
    """The tuned-settings file of one expert kind (``tuned/<algo>.yaml``), parsed once.

    Raises:
        ValueError: no such file, or not a mapping with the `required` entry.
    """
    import yaml

    path = tuned_dir() / f"{algo}.yaml"
    if not path.is_file():
        raise ValueError(f"no tuned settings for algo {algo!r}: {path} does not exist")
    data = yaml.safe_load(path.read_text())
    if not isinstance(data, dict) or required not in data:
        raise ValueError(f"{path}: expected a mapping with a {required!r} entry")
    return data


def _normalize_arg(value: Any, where: str) -> dict[str, Any] | None:
    if value is None or value is False:
        return None
    if value is True:
        return {"norm_obs": True, "norm_reward": True}
    if isinstance(value, Mapping):
        unknown = set(value) - {"norm_obs", "norm_reward", "clip_obs", "clip_reward", "gamma"}
        if unknown:
            raise ValueError(f"{where}: unknown VecNormalize option(s) {sorted(unknown)}")
        return dict(value)
    raise ValueError(f"{where}: normalize must be false, true or a mapping, got {value!r}")


def _check_budget(value: Any, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | float) or int(value) != value:
        raise ValueError(f"{where} must be a positive integer, got {value!r}")
    if value <= 0:
        raise ValueError(f"{where} must be > 0, got {value!r}")
    return int(value)


def _apply(settings: TunedSettings, entry: Mapping[str, Any], where: str) -> None:
    unknown = set(entry) - _SETTING_KEYS
    if unknown:
        raise ValueError(
            f"{where}: unknown key(s) {sorted(unknown)}; expected {sorted(_SETTING_KEYS)}"
        )
    if "total_timesteps" in entry:
        settings.total_timesteps = _check_budget(
            entry["total_timesteps"], f"{where}.total_timesteps"
        )
    if "n_envs" in entry:
        settings.n_envs = _check_budget(entry["n_envs"], f"{where}.n_envs")
    if "normalize" in entry:
        settings.normalize = _normalize_arg(entry["normalize"], f"{where}.normalize")
    if "policy" in entry:
        settings.policy = str(entry["policy"])
    if "hyperparams" in entry:
        settings.hyperparams = copy.deepcopy(dict(entry["hyperparams"] or {}))


def tuned_settings(algo: str, task: str) -> TunedSettings:
    """The tuned settings of ``algo`` for ``task`` (see the module docstring for the lookup).

    Raises:
        ValueError: unknown algo or task, or a malformed settings file.
    """
    if algo not in RL_ALGOS:
        raise ValueError(f"unknown algo {algo!r}; expected one of {', '.join(RL_ALGOS)}")
    from dtail.envs import get_task

    entry = get_task(task)  # unknown task -> ValueError with close matches
    data = tuned_file(algo)
    tasks = data.get("tasks") or {}
    settings = TunedSettings(algo=algo, task=task, source="default", total_timesteps=1)
    _apply(settings, data["default"], f"{algo}.yaml default")
    for key in (task, entry.variant_of):
        if key is not None and key in tasks:
            settings.source = f"tasks.{key}"
            _apply(settings, tasks[key], f"{algo}.yaml tasks.{key}")
            break
    return settings


def activation_class(name: str) -> Any:
    """The torch activation class of a config name (`ACTIVATION_NAMES`), or None if unknown."""
    import torch.nn as nn

    classes = {
        "tanh": nn.Tanh,
        "relu": nn.ReLU,
        "elu": nn.ELU,
        "leaky_relu": nn.LeakyReLU,
        "gelu": nn.GELU,
        "silu": nn.SiLU,
    }
    return classes.get(name.lower())


def linear_schedule(initial: float) -> Any:
    """A schedule decaying linearly from ``initial`` (start of training) to 0 (its end)."""
    from stable_baselines3.common.utils import LinearSchedule

    return LinearSchedule(start=float(initial), end=0.0, end_fraction=1.0)


def _resolve_value(key: str, value: Any) -> Any:
    if isinstance(value, str) and value.startswith("lin_"):
        try:
            return linear_schedule(float(value[4:]))
        except ValueError as e:
            raise ValueError(f"hyperparams.{key}: bad linear schedule {value!r}") from e
    return value


def resolve_hyperparams(hyperparams: Mapping[str, Any]) -> dict[str, Any]:
    """Hyper-parameters as the SB3 constructors take them (schedules, activation classes).

    Raises:
        ValueError: a malformed ``lin_`` schedule or an unknown activation name.
    """
    out = {key: _resolve_value(key, value) for key, value in hyperparams.items()}
    policy_kwargs = out.get("policy_kwargs")
    if policy_kwargs is not None:
        policy_kwargs = dict(policy_kwargs)
        act = policy_kwargs.get("activation_fn")
        if isinstance(act, str):
            cls = activation_class(act)
            if cls is None:
                raise ValueError(
                    f"policy_kwargs.activation_fn: unknown activation {act!r}; "
                    f"expected one of {', '.join(ACTIVATION_NAMES)}"
                )
            policy_kwargs["activation_fn"] = cls
        if "net_arch" in policy_kwargs and isinstance(policy_kwargs["net_arch"], Mapping):
            policy_kwargs["net_arch"] = {k: list(v) for k, v in policy_kwargs["net_arch"].items()}
        elif "net_arch" in policy_kwargs and policy_kwargs["net_arch"] is not None:
            policy_kwargs["net_arch"] = list(policy_kwargs["net_arch"])
        out["policy_kwargs"] = policy_kwargs
    return out
