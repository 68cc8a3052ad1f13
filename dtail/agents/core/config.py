"""Mapping round-trips shared by the dataclass configs of the agents and baselines."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, fields
from typing import Any, ClassVar, TypeVar

__all__ = ["ConfigDict"]

C = TypeVar("C", bound="ConfigDict")


class ConfigDict:
    """`from_dict` (unknown keys raise `ValueError` naming `_label`) and `to_dict` (tuples as
    lists) for a dataclass config."""

    _label: ClassVar[str] = "config"

    @classmethod
    def from_dict(cls: type[C], values: Mapping[str, Any]) -> C:
        """A config from a mapping (e.g. a Hydra node); unknown keys raise `ValueError`."""
        known = {f.name for f in fields(cls)}  # type: ignore[arg-type]
        unknown = sorted(set(values) - known - {"name"})
        if unknown:
            raise ValueError(f"unknown {cls._label} config keys {unknown}; known: {sorted(known)}")
        return cls(**{k: v for k, v in values.items() if k in known})

    def to_dict(self) -> dict[str, Any]:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()}  # type: ignore[call-overload]
