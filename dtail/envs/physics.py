"""Physics overrides (domain shift) for MuJoCo environments, addressed by MuJoCo name.

An override set is a nested mapping ``kind -> {name -> value}``:

- ``body_mass``: ``{body name: mass}`` → ``model.body_mass[body]``;
- ``geom_friction``: ``{geom: [sliding, torsional, rolling]}`` → ``model.geom_friction[geom]``.
  ``geom`` is a geom name, or ``"body:<body name>"`` for every geom attached to that body
  (many models, e.g. the Adroit door, leave their geoms unnamed);
- ``dof_damping``: ``{joint name: damping}`` → ``model.dof_damping`` of every dof of the joint.

Names are resolved with ``mujoco.mj_name2id`` on the env's own ``model``. After writing the
values, ``mujoco.mj_setConst`` recomputes the model's derived constants, so the result is the
same model as if the XML had been edited. The `PhysicsOverrides` wrapper applies a set and
records it (``env.get_wrapper_attr("physics")``) together with the values it replaced
(``env.get_wrapper_attr("physics_defaults")``).
"""

from __future__ import annotations

import difflib
from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import RecordConstructorArgs

__all__ = [
    "OVERRIDE_KINDS",
    "PHYSICS_LIMITS",
    "Physics",
    "PhysicsOverrides",
    "apply_physics",
    "merge_physics",
    "normalize_physics",
]

#: ``kind -> {name -> value}``; values are floats (mass, damping) or 3 floats (friction).
Physics = Mapping[str, Mapping[str, Any]]

#: The supported override kinds.
OVERRIDE_KINDS: tuple[str, ...] = ("body_mass", "geom_friction", "dof_damping")

_BODY_SELECTOR = "body:"

#: ``kind -> (highest value, the allowed range in words)``: the physically sensible range of
#: each override's values (bodies a hand or a robot arm moves, MuJoCo friction
#: coefficients, joint damping). Values outside are refused, naming the range.
PHYSICS_LIMITS: dict[str, tuple[float, str]] = {
    "body_mass": (1e4, "(0, 10000] kg"),
    "geom_friction": (100.0, "[0, 100] (each coefficient)"),
    "dof_damping": (1e4, "[0, 10000]"),
}


def normalize_physics(physics: Physics | None) -> dict[str, dict[str, Any]]:
    """Validate the kinds and value shapes of ``physics``; return a plain JSON-able copy.

    Names are not checked here (that needs the model, see `apply_physics`).

    Raises:
        ValueError: unknown kind (the message lists the kinds), a non-string name, or a value
            that is not a finite non-negative float (3 of them for ``geom_friction``;
            masses must be positive) or lies outside its kind's `PHYSICS_LIMITS`.
    """
    if physics is None:
        return {}
    if not isinstance(physics, Mapping):
        raise ValueError(f"physics must be a mapping kind -> {{name: value}}, got {physics!r}")
    normalized: dict[str, dict[str, Any]] = {}
    for kind, by_name in physics.items():
        if kind not in OVERRIDE_KINDS:
            raise ValueError(
                f"unknown physics override kind {kind!r}; known kinds: {', '.join(OVERRIDE_KINDS)}"
            )
        if not isinstance(by_name, Mapping):
            raise ValueError(f"physics[{kind!r}] must be a mapping name -> value, got {by_name!r}")
        normalized[kind] = {}
        for name, value in by_name.items():
            if not isinstance(name, str):
                raise ValueError(f"physics[{kind!r}] keys must be MuJoCo names, got {name!r}")
            normalized[kind][name] = _normalize_value(kind, name, value)
    return normalized


def _normalize_value(kind: str, name: str, value: Any) -> float | list[float]:
    where = f"physics[{kind!r}][{name!r}]"
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{where} must be numeric, got {value!r}") from error
    expected_shape = (3,) if kind == "geom_friction" else ()
    if array.shape != expected_shape:
        what = "3 floats [sliding, torsional, rolling]" if expected_shape else "a single float"
        raise ValueError(f"{where} must be {what}, got {value!r}")
    if not np.all(np.isfinite(array)) or np.any(array < 0):
        raise ValueError(f"{where} must be finite and non-negative, got {value!r}")
    if kind == "body_mass" and float(array) <= 0:
        raise ValueError(f"{where} must be a positive mass, got {value!r}")
    high, allowed = PHYSICS_LIMITS[kind]
    if np.any(array > high):
        raise ValueError(
            f"{where} must lie in {allowed} (dtail.envs.physics.PHYSICS_LIMITS), got {value!r}"
        )
    return [float(x) for x in array] if expected_shape else float(array)


def merge_physics(base: Physics | None, extra: Physics | None) -> dict[str, dict[str, Any]]:
    """``base`` overridden by ``extra``, kind by kind and name by name (both normalized)."""
    merged = normalize_physics(base)
    for kind, by_name in normalize_physics(extra).items():
        merged.setdefault(kind, {}).update(by_name)
    return merged


def _names(model: Any, obj_type: Any, count: int) -> list[str]:
    import mujoco

    names = (mujoco.mj_id2name(model, obj_type, i) for i in range(count))
    return [name for name in names if name]


def _unknown_name(kind: str, name: str, valid: list[str]) -> ValueError:
    close = difflib.get_close_matches(name, valid, n=3)
    if kind == "geom_friction" and _BODY_SELECTOR + name in valid:
        close = [_BODY_SELECTOR + name]
    hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
    return ValueError(
        f"physics[{kind!r}]: unknown MuJoCo name {name!r}{hint} Valid names: {', '.join(valid)}"
    )


def _body_ids(model: Any, kind: str, name: str) -> list[int]:
    import mujoco

    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
    if body < 0:
        raise _unknown_name(kind, name, _names(model, mujoco.mjtObj.mjOBJ_BODY, model.nbody))
    return [int(body)]


def _geom_ids(model: Any, kind: str, name: str) -> list[int]:
    import mujoco

    if name.startswith(_BODY_SELECTOR):
        body_name = name[len(_BODY_SELECTOR) :]
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body_name)
        geoms = [g for g in range(model.ngeom) if body >= 0 and model.geom_bodyid[g] == body]
        if geoms:
            return geoms
    else:
        geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
        if geom >= 0:
            return [int(geom)]
    bodies_with_geoms = sorted(set(model.geom_bodyid.tolist()))
    body_names = (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in bodies_with_geoms)
    valid = _names(model, mujoco.mjtObj.mjOBJ_GEOM, model.ngeom)
    valid += [_BODY_SELECTOR + body for body in body_names if body]
    raise _unknown_name(kind, name, valid)


def _dof_ids(model: Any, kind: str, name: str) -> list[int]:
    import mujoco

    joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
    if joint < 0:
        raise _unknown_name(kind, name, _names(model, mujoco.mjtObj.mjOBJ_JOINT, model.njnt))
    dofs_per_type = {
        mujoco.mjtJoint.mjJNT_FREE: 6,
        mujoco.mjtJoint.mjJNT_BALL: 3,
        mujoco.mjtJoint.mjJNT_SLIDE: 1,
        mujoco.mjtJoint.mjJNT_HINGE: 1,
    }
    start = int(model.jnt_dofadr[joint])
    return list(range(start, start + dofs_per_type[model.jnt_type[joint]]))


def apply_physics(model: Any, data: Any, physics: Physics | None) -> dict[str, dict[str, Any]]:
    """Write ``physics`` into the MuJoCo ``model`` in place and return the replaced values.

    Every name is resolved before anything is written, so an invalid set leaves the model
    untouched.

    Args:
        model: the env's ``mujoco.MjModel``.
        data: the env's ``mujoco.MjData`` (used by ``mj_setConst``).
        physics: the overrides, see the module docstring.

    Returns:
        ``kind -> {name -> previous value}`` in the same layout as ``physics``; a name that
        selects several elements (``"body:door"``, a ball joint) maps to the list of their
        previous values.

    Raises:
        ValueError: unknown kind, bad value, or a name the model does not have (the message
            lists the valid names).
    """
    import mujoco

    overrides = normalize_physics(physics)
    resolve = {"body_mass": _body_ids, "geom_friction": _geom_ids, "dof_damping": _dof_ids}
    plan = [
        (kind, name, resolve[kind](model, kind, name), value)
        for kind, by_name in overrides.items()
        for name, value in by_name.items()
    ]
    defaults: dict[str, dict[str, Any]] = {}
    for kind, name, ids, value in plan:
        array = getattr(model, kind)  # the override kinds are MjModel field names
        previous = [np.asarray(array[i], dtype=np.float64).tolist() for i in ids]
        defaults.setdefault(kind, {})[name] = previous[0] if len(previous) == 1 else previous
        for i in ids:
            array[i] = value
    if plan:
        mujoco.mj_setConst(model, data)
    return defaults


class PhysicsOverrides(gym.Wrapper[Any, Any, Any, Any], RecordConstructorArgs):
    """Applies physics overrides to the wrapped MuJoCo env's model once, at construction.

    Attributes:
        physics: the applied overrides, normalized to plain lists/floats (``{}`` when none);
            read it through any wrapper stack with ``env.get_wrapper_attr("physics")``.
        physics_defaults: the model values they replaced, in the same layout.

    Raises:
        ValueError: see `apply_physics`; also when ``physics`` is non-empty and the env has
            no MuJoCo ``model``.
    """

    def __init__(self, env: gym.Env[Any, Any], *, physics: Physics | None) -> None:
        normalized = normalize_physics(physics)
        RecordConstructorArgs.__init__(self, physics=normalized)
        gym.Wrapper.__init__(self, env)
        self.physics = normalized
        self.physics_defaults: dict[str, dict[str, Any]] = {}
        if normalized:
            base = env.unwrapped
            model, data = getattr(base, "model", None), getattr(base, "data", None)
            if model is None or data is None:
                raise ValueError(
                    f"physics overrides need a MuJoCo env; {type(base).__name__} has no model"
                )
            self.physics_defaults = apply_physics(model, data, normalized)
