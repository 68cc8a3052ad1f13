"""Adroit experts without planning: a scripted phase controller for ``door`` (and its
variants), and the reference-replay hammer expert (`dtail.experts.adroit_hammer`) behind
the same `adroit_expert` / ``expert=adroit``.

The Adroit arm and hand are driven by affine position servos: an action sets actuator
controls ``ctrl = act_mean + a · act_rng`` and the servo force is ``gain · ctrl + b1 · q``
(for the arm 500·ctrl − 200·q, so an arm joint rests at q = 2.5·ctrl, not at ctrl; the
wrist and fingers rest at q = ctrl). `AdroitDoorExpert` reads the live simulator state of
the attached env (like `dtail.experts.MPPIExpert`, it does not use the observation) and runs
a four-phase state machine per episode:

1. *reach*: move the palm site ``S_grasp`` to an offset of the handle site ``S_handle``, by
   damped least-squares inverse kinematics on the four arm joints (``ARTz ARRx ARRy ARRz``)
   with the Jacobian of the env's own model (``mj_jacSite``); the arm command is the joint
   target plus gravity feed-forward (``qfrc_bias``) and a small integral term;
2. *grasp*: close the fingers for a few steps;
3. *turn*: push the palm down past the handle until the latch angle reaches ``latch_open``;
4. *pull*: move the palm towards where the handle would be with the door ``pull_ahead`` rad
   further open (the handle's circle about the hinge axis), outwards and down by fixed
   offsets; if the palm loses the handle (farther than ``regrasp_dist``) it reaches again.

Everything it reads comes from the env's own model and data, so a shifted model
(``door-friction4`` or any ``physics=``) is acted in as it is. Nothing is planned: an
episode costs about as much as its 200 env steps. Parameters per task:
``dtail/configs/expert/tuned/adroit.yaml`` (found by random search on training seeds,
docs/experts.md).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["DOOR_DEFAULTS", "AdroitDoorExpert", "adroit_expert", "adroit_settings", "adroit_tasks"]

_BASE_TASKS = ("door", "hammer")

#: The controller's parameters with hand-picked starting values (metres, radians, steps);
#: the tuned values per task are in ``tuned/adroit.yaml``.
DOOR_DEFAULTS: Mapping[str, float] = {
    "reach_dx": 0.0,  # palm target relative to the handle site (world frame)
    "reach_dy": -0.02,
    "reach_dz": 0.02,
    "reach_tol": 0.03,  # reach is done when the palm is this close to its target
    "ik_gain": 1.0,  # fraction of the IK correction applied per step
    "ik_ki": 0.02,  # integral gain of the arm command
    "ik_damping": 1e-3,  # damping of the least-squares IK
    "ik_step": 0.08,  # largest arm-command offset per step while reaching (rad or m)
    "press_step": 0.2,  # the same while turning and pulling (bounds the force)
    "grasp_steps": 10,
    "finger_close": 1.0,  # normalized action of the finger flexion joints when closed
    "thumb_close": 1.0,  # normalized action of THJ4, THJ1, THJ0 when closed
    "turn_dz": -0.08,  # turn: palm target this far below the handle
    "latch_open": 1.0,  # latch angle (rad) at which pulling starts
    "pull_ahead": 0.3,  # pull target: the handle's place this far (rad) further open
    "pull_out": 0.0,  # and this far away from the hinge axis
    "pull_dz": -0.03,  # and this far up (negative: down)
    "regrasp_dist": 1.0,  # reach again when the palm is this far from the handle
}


def merge_params(
    who: str, defaults: Mapping[str, float], given: Mapping[str, Any] | None
) -> dict[str, float]:
    """`defaults` with `given` over them, as floats; an unknown name is a `ValueError` naming
    `who` and the known ones (the Adroit experts' parameter check)."""
    given = dict(given or {})
    unknown = set(given) - set(defaults)
    if unknown:
        raise ValueError(
            f"{who}: unknown parameter(s) {sorted(unknown)}; expected {sorted(defaults)}"
        )
    return {**defaults, **{k: float(v) for k, v in given.items()}}


def adroit_base(env: Any, who: str, attrs: tuple[str, ...], what: str = "Adroit env") -> Any:
    """``env.unwrapped`` if it has every attribute in `attrs` (a MuJoCo Adroit env), else a
    `TypeError` naming `who` and the missing attribute."""
    base = env.unwrapped
    for attr in attrs:
        if not hasattr(base, attr):
            raise TypeError(f"{who} needs a MuJoCo {what} (with {attr!r}), got {type(base)!r}")
    return base


def _resolve(model: Any, kind: Any, name: str) -> int:
    import mujoco

    idx = mujoco.mj_name2id(model, kind, name)
    if idx < 0:
        raise ValueError(f"the Adroit door model has no {name!r} ({kind})")
    return int(idx)


class AdroitDoorExpert:
    """The scripted door controller of the module docstring.

    Args:
        task: ``door`` or a variant of it (``door-friction4``…).
        params: controller parameters overriding `DOOR_DEFAULTS` (unknown names raise).
        seed: recorded only; the controller is deterministic.

    Attributes:
        kind: ``"adroit"``.
        phase: the state machine's current phase (``reach``, ``grasp``, ``turn``, ``pull``).
        params: the full parameter mapping in use.
    """

    kind = "adroit"

    def __init__(
        self, task: str, *, params: Mapping[str, float] | None = None, seed: int = 0
    ) -> None:
        if _base_task(task) != "door":
            raise ValueError(
                f"AdroitDoorExpert is for door and its variants, not {task!r} "
                "(adroit_expert picks the hammer expert for hammer)"
            )
        self.task = task
        self.params = merge_params("AdroitDoorExpert", DOOR_DEFAULTS, params)
        self.seed = int(seed)
        self._env: Any = None
        self.phase = "unattached"

    def __repr__(self) -> str:
        return f"AdroitDoorExpert(task={self.task!r}, params={self.params})"

    def attach(self, env: Any) -> None:
        """Act on ``env``'s simulator state from now on (call after each reset)."""
        import mujoco

        base = adroit_base(env, "AdroitDoorExpert", ("model", "data", "act_mean", "act_rng"))
        m = base.model
        self._env = base
        self.model, self.data = m, base.data
        self.act_mean = np.asarray(base.act_mean, dtype=np.float64)
        self.act_rng = np.asarray(base.act_rng, dtype=np.float64)
        joints = m.actuator_trnid[:, 0]
        self.qadr = m.jnt_qposadr[joints]
        self.dadr = m.jnt_dofadr[joints]
        names = [m.joint(int(j)).name for j in joints]
        index = {name: i for i, name in enumerate(names)}
        self.arm = [index[n] for n in ("ARTz", "ARRx", "ARRy", "ARRz")]
        self.arm_range = m.jnt_range[joints[self.arm]]
        # The servo rests where gain·ctrl + b1·q = 0, i.e. at ctrl = (−b1 / gain)·q.
        self.arm_gain = m.actuator_gainprm[self.arm, 0].copy()
        self.ctrl_per_q = -m.actuator_biasprm[self.arm, 1] / self.arm_gain
        self.open_hand = np.zeros(len(names))
        self.flexion = np.array(
            [n[:2] in ("FF", "MF", "RF", "LF") and n[-1] in "012" for n in names]
        )
        self.thumb = np.array([n in ("THJ4", "THJ1", "THJ0") for n in names])
        self.little_j4 = np.array([n == "LFJ4" for n in names])
        self.palm = _resolve(m, mujoco.mjtObj.mjOBJ_SITE, "S_grasp")
        self.handle = _resolve(m, mujoco.mjtObj.mjOBJ_SITE, "S_handle")
        self.hinge_joint = _resolve(m, mujoco.mjtObj.mjOBJ_JOINT, "door_hinge")
        self.hinge = int(m.jnt_qposadr[self.hinge_joint])
        self.latch = int(m.jnt_qposadr[_resolve(m, mujoco.mjtObj.mjOBJ_JOINT, "latch")])
        self.jacp = np.zeros((3, m.nv))
        self.jacr = np.zeros((3, m.nv))
        self.cmd = self.data.qpos[self.qadr[self.arm]].copy()  # arm joint targets
        self.integ = np.zeros(len(self.arm))
        self.phase, self.phase_t = "reach", 0

    def _fingers(self, close: float, thumb: float) -> NDArray[np.float64]:
        out = np.zeros(len(self.open_hand))
        out[self.flexion] = close
        out[self.thumb] = thumb
        out[self.little_j4] = -1.0
        return out

    def _ik(self, target: NDArray[np.float64], max_step: float) -> None:
        """Move the arm command towards putting the palm at ``target`` (damped LS + PI)."""
        import mujoco

        p = self.params
        mujoco.mj_jacSite(self.model, self.data, self.jacp, self.jacr, self.palm)
        jac = self.jacp[:, self.dadr[self.arm]]
        err = target - self.data.site_xpos[self.palm]
        dq = jac.T @ np.linalg.solve(jac @ jac.T + p["ik_damping"] * np.eye(3), err)
        dq *= p["ik_gain"]
        step = float(np.max(np.abs(dq)))
        if step > max_step:
            dq *= max_step / step
        self.integ = np.clip(self.integ + p["ik_ki"] * dq, -0.5, 0.5)
        q = self.data.qpos[self.qadr[self.arm]]
        self.cmd = np.clip(q + dq + self.integ, self.arm_range[:, 0], self.arm_range[:, 1])

    def _action(self, fingers: NDArray[np.float64]) -> NDArray[np.float32]:
        a = fingers.copy()
        # Joint target → servo control, plus the gravity / Coriolis torque as feed-forward.
        bias = self.data.qfrc_bias[self.dadr[self.arm]]
        ctrl = self.cmd * self.ctrl_per_q + bias / self.arm_gain
        a[self.arm] = (ctrl - self.act_mean[self.arm]) / self.act_rng[self.arm]
        return np.clip(a, -1.0, 1.0).astype(np.float32)

    def _next(self, phase: str) -> None:
        self.phase, self.phase_t = phase, 0

    def _step(self) -> NDArray[np.float32]:
        p = self.params
        d = self.data
        handle = d.site_xpos[self.handle].copy()
        palm = d.site_xpos[self.palm]
        closed = self._fingers(p["finger_close"], p["thumb_close"])
        reach = handle + np.array([p["reach_dx"], p["reach_dy"], p["reach_dz"]])
        if self.phase == "reach":
            self._ik(reach, p["ik_step"])
            if np.linalg.norm(palm - reach) < p["reach_tol"]:
                self._next("grasp")
            return self._action(self._fingers(-1.0, -1.0))
        if self.phase == "grasp":
            self._ik(reach, p["ik_step"])
            if self.phase_t >= p["grasp_steps"]:
                self._next("turn")
            return self._action(closed)
        if self.phase == "turn":
            self._ik(handle + np.array([0.0, p["reach_dy"], p["turn_dz"]]), p["press_step"])
            if d.qpos[self.latch] >= p["latch_open"]:
                self._next("pull")
            return self._action(closed)
        anchor = d.xanchor[self.hinge_joint]
        rel = handle - anchor
        c, s = np.cos(p["pull_ahead"]), np.sin(p["pull_ahead"])
        ahead = np.array([c * rel[0] - s * rel[1], s * rel[0] + c * rel[1], rel[2]])
        target = anchor + ahead
        target[:2] += p["pull_out"] * ahead[:2] / max(float(np.linalg.norm(ahead[:2])), 1e-9)
        target[2] += p["pull_dz"]
        self._ik(target, p["press_step"])
        if np.linalg.norm(palm - handle) > p["regrasp_dist"]:
            self._next("reach")  # lost the handle: reach for it again
            self.integ[:] = 0.0
        return self._action(closed)

    def hold_action(self) -> NDArray[np.float32]:
        """An action that keeps the arm where it is now (its servo targets at the current
        joint positions, gravity fed forward) with the hand as the phase has it (open while
        reaching, closed after): what GAMA-PA's door alignment tasks hold once done.

        Raises:
            RuntimeError: no env attached (`attach`).
        """
        if self._env is None:
            raise RuntimeError("AdroitDoorExpert.hold_action: call attach(env) first")
        p = self.params
        self.cmd = self.data.qpos[self.qadr[self.arm]].copy()
        self.integ[:] = 0.0
        if self.phase == "reach":
            return self._action(self._fingers(-1.0, -1.0))
        return self._action(self._fingers(p["finger_close"], p["thumb_close"]))

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float32], None]:
        """The controller's action for the attached env's current state (SB3 signature).

        ``observation`` is not used (the controller reads the simulator); the controller is
        deterministic whatever ``deterministic`` says.

        Raises:
            RuntimeError: no env attached (`attach`).
        """
        del observation, state, episode_start, deterministic
        if self._env is None:
            raise RuntimeError("AdroitDoorExpert.predict: call attach(env) after env.reset() first")
        action = self._step()
        self.phase_t += 1
        return action, None


def adroit_tasks() -> tuple[str, ...]:
    """Base tasks with a scripted Adroit controller (their variants work too)."""
    return _BASE_TASKS


def _tuned() -> dict[str, Any]:
    from dtail.experts.settings import tuned_file

    return tuned_file("adroit", required="tasks")


def _base_task(name: str) -> str:
    """The base task of ``name`` (``door`` for ``door-friction4``).

    Raises:
        ValueError: a task without a scripted Adroit controller.
    """
    from dtail.envs import get_task

    entry = get_task(name)
    base = entry.variant_of or entry.name
    if base not in _BASE_TASKS:
        raise ValueError(
            f"no scripted Adroit controller for {name!r}; it supports {', '.join(_BASE_TASKS)}"
            " and their variants"
        )
    return base


def _defaults(base: str) -> Mapping[str, float]:
    if base == "hammer":
        from dtail.experts.adroit_hammer import HAMMER_DEFAULTS

        return HAMMER_DEFAULTS
    return DOOR_DEFAULTS


def adroit_settings(name: str, **overrides: float) -> dict[str, float]:
    """The tuned parameters of task ``name`` (its own entry in ``tuned/adroit.yaml``, else
    its base task's), with ``overrides`` (names: `DOOR_DEFAULTS` for door,
    `dtail.experts.adroit_hammer.HAMMER_DEFAULTS` for hammer).

    Raises:
        ValueError: a task without a scripted Adroit controller, or unknown parameters.
    """
    base = _base_task(name)
    tasks = _tuned()["tasks"]
    values = dict(tasks.get(name) or tasks.get(base) or {})
    values.update(overrides)
    known = _defaults(base)
    unknown = set(values) - set(known)
    if unknown:
        raise ValueError(
            f"unknown Adroit controller parameter(s) {sorted(unknown)} for {base}; "
            f"expected {sorted(known)}"
        )
    return {k: float(v) for k, v in values.items()}


def adroit_expert(name: str, *, seed: int = 0, **overrides: float) -> Any:
    """The Adroit expert for ``name`` with its tuned parameters (``tuned/adroit.yaml``): an
    `AdroitDoorExpert` for door and its variants, an
    `dtail.experts.adroit_hammer.AdroitHammerExpert` for hammer and its variants.

    Args:
        name: ``door``, ``hammer`` or a variant.
        seed: recorded only for the door (deterministic); seeds the hammer expert's
            fallback search.
        **overrides: parameters, e.g. ``pull_ahead=0.4`` (door) or ``verify=0`` (hammer).
    """
    params = adroit_settings(name, **overrides)
    if _base_task(name) == "hammer":
        from dtail.experts.adroit_hammer import AdroitHammerExpert

        return AdroitHammerExpert(name, params=params, seed=seed)
    return AdroitDoorExpert(name, params=params, seed=seed)
