"""Mapping round-trips and field checks shared by the dataclass configs of the agents and
baselines.

Every field of a `ConfigDict` dataclass is checked against its annotation when the config
is built (directly or through `from_dict`): ``int`` fields take integers (a float holding a
whole number, e.g. ``1e5`` from YAML, is converted), ``float`` fields finite numbers,
``bool`` fields true/false, ``str`` fields strings, ``tuple[int, ...]`` fields sequences of
integers (positive ones for the hidden-layer sizes ``*_hidden``), ``X | None`` fields also
None. All problems are reported together in one `ConfigError`.
"""

from __future__ import annotations

import math
import numbers
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import asdict, fields
from typing import Any, ClassVar, TypeVar

__all__ = ["ConfigDict", "ConfigError"]

C = TypeVar("C", bound="ConfigDict")


class ConfigError(ValueError):
    """Invalid config values. `problems` lists each one, starting with the field's name
    (e.g. ``"lr must be a number, got 'abc'"``); the message joins them."""

    def __init__(self, label: str, problems: Sequence[str]) -> None:
        self.label = label
        self.problems = list(problems)
        super().__init__(f"invalid {label} config: " + "; ".join(self.problems))


_MISSING = object()


def _is_int(value: Any) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def _as_int(value: Any) -> Any:
    """`value` as an int, or `_MISSING` when it is no whole number."""
    if _is_int(value):
        return int(value)
    if (
        isinstance(value, numbers.Real)
        and not isinstance(value, bool)
        and math.isfinite(float(value))
        and float(value).is_integer()
    ):
        return int(value)
    return _MISSING


def _check_value(name: str, hint: Any, value: Any) -> tuple[Any, str | None]:
    """(`value` converted to `hint`, None) or (value, the problem)."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None, None
        inner = [a for a in args if a is not type(None)]
        if len(inner) == 1:
            out, problem = _check_value(name, inner[0], value)
            if problem is not None and type(None) in args:
                problem += " (or null)"
            return out, problem
        return value, None
    if hint is bool:
        if isinstance(value, bool) or type(value).__name__ == "bool_":
            return bool(value), None
        return value, f"{name} must be true or false, got {value!r}"
    if hint is int:
        out = _as_int(value)
        if out is _MISSING:
            return value, f"{name} must be an integer, got {value!r}"
        return out, None
    if hint is float:
        if not isinstance(value, numbers.Real) or isinstance(value, bool):
            return value, f"{name} must be a number, got {value!r}"
        if not math.isfinite(float(value)):
            return value, f"{name} must be a finite number, got {value!r}"
        return float(value), None
    if hint is str:
        if not isinstance(value, str):
            return value, f"{name} must be a string, got {value!r}"
        return value, None
    if origin is tuple and len(args) == 2 and args[1] is Ellipsis and args[0] is int:
        positive = name.endswith("_hidden")
        what = "positive integers (layer sizes)" if positive else "integers"
        problem = f"{name} must be a list of {what}, got {value!r}"
        if isinstance(value, str | bytes | Mapping):
            return value, problem
        try:
            items = list(value)  # a list, tuple or OmegaConf ListConfig
        except TypeError:
            return value, problem
        ints = [_as_int(v) for v in items]
        if any(v is _MISSING or (positive and v <= 0) for v in ints):
            return value, f"{name} must be a list of {what}, got {items!r}"
        return tuple(ints), None
    return value, None


class ConfigDict:
    """`from_dict` (unknown keys raise `ValueError` naming `_label`), `to_dict` (tuples as
    lists) and the per-field type checks of the module docstring for a dataclass config.
    A subclass's `__post_init__` calls ``super().__post_init__()`` first; a subclass adds
    its range checks in `_value_problems`."""

    _label: ClassVar[str] = "config"

    def __post_init__(self) -> None:
        problems = self._type_problems()
        bad = {p.split(" ", 1)[0] for p in problems}
        problems += self._value_problems(bad)
        if problems:
            raise ConfigError(self._label, problems)

    def _type_problems(self) -> list[str]:
        """Checks and converts every field against its annotation; returns the problems."""
        hints = typing.get_type_hints(type(self))
        problems: list[str] = []
        for f in fields(self):  # type: ignore[arg-type]
            value, problem = _check_value(f.name, hints.get(f.name, Any), getattr(self, f.name))
            if problem is None:
                setattr(self, f.name, value)
            else:
                problems.append(problem)
        return problems

    def _value_problems(self, skip: set[str]) -> list[str]:
        """Range checks of the subclass; `skip` names fields of the wrong type."""
        return []

    @classmethod
    def from_dict(cls: type[C], values: Mapping[str, Any]) -> C:
        """A config from a mapping (e.g. a Hydra node); unknown keys and values of the wrong
        type or range raise `ConfigError` (a `ValueError`) listing every problem."""
        if not isinstance(values, Mapping):
            raise ConfigError(cls._label, [f"the config must be a mapping, got {values!r}"])
        known = {f.name for f in fields(cls)}  # type: ignore[arg-type]
        unknown = sorted(set(values) - known - {"name"}, key=str)
        problems = []
        if unknown:
            problems.append(f"unknown {cls._label} config keys {unknown}; known: {sorted(known)}")
        try:
            config = cls(**{k: v for k, v in values.items() if k in known})
        except ConfigError as e:
            problems += e.problems
        if problems:
            raise ConfigError(cls._label, problems)
        return config

    def to_dict(self) -> dict[str, Any]:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()}  # type: ignore[call-overload]
