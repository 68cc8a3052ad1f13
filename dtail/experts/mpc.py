"""A sampling-based MPC expert (MPPI) for the Adroit ``door`` and ``hammer`` tasks.

`MPPIExpert` plans with the env's own MuJoCo model, starting every plan from a copy of the
live simulator state (``mujoco.mj_getState`` of the env's ``MjData``, full physics). Each
control step it samples ``n_samples`` perturbations of a nominal action sequence over
``horizon`` env steps (time-correlated Gaussian noise in the env's normalized [-1, 1] action
space), rolls all of them out with ``mujoco.rollout`` (C++, single thread, the env's
``frame_skip`` MuJoCo steps per env step, ``ctrl = act_mean + a · act_rng`` exactly as the env
maps actions), scores them with a task reward computed from the rolled-out states
(`DoorReward`, `HammerReward`), and moves the nominal sequence to the exponentially weighted
average of the samples (MPPI). It executes the first action and shifts the plan.

The env itself is never stepped by the planner; ``attach(env)`` (called by
`dtail.experts.collect_demos` after every reset) hands it the env whose state it copies.

**Which reward it plans on.** gymnasium-robotics' v1 Adroit dense rewards (1.4.2 here) give
``+0.1 · ‖palm − handle‖`` (door) and ``+0.1 · ‖palm − hammer‖`` (hammer): a bonus for
staying *away* from the object, a sign flip against D4RL's original reward (gymnasium-robotics
warns about the change on import). ``reward="env"`` plans on the shipped formula as it is;
the default ``reward="shaped"`` plans on a documented task reward (the D4RL terms with the
reach sign corrected, plus a latch term for the door, a lift and strike shaping for the
hammer). Collected demonstrations always record the env's own reward. See docs/experts.md.
"""

from __future__ import annotations

import copy
import functools
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dtail.experts.adroit import adroit_base

__all__ = [
    "DoorReward",
    "HammerReward",
    "MPPIConfig",
    "MPPIExpert",
    "TaskReward",
    "mpc_expert",
    "mpc_settings",
    "mpc_tasks",
]

#: Tasks `mpc_expert` knows, by their base task.
_BASE_TASKS = ("door", "hammer")


@dataclass
class MPPIConfig:
    """Planner settings (per-task defaults: ``dtail/configs/expert/tuned/mpc.yaml``).

    Attributes:
        horizon: planning horizon in env steps.
        n_samples: sampled action sequences per iteration (one of them is the nominal).
        n_iterations: MPPI updates per control step.
        noise_std: std of the action perturbations (normalized action units).
        noise_beta: AR(1) time correlation of the perturbations (0: white noise).
        temperature: softmax temperature on returns scaled to [0, 1] over the samples.
        gamma: discount of the planning return.
        reward: ``"shaped"`` (the task reward of the module docstring) or ``"env"`` (the
            shipped dense reward formula, sign bug included).
        reward_weights: overrides of the shaped reward's weights (`DoorReward`,
            `HammerReward` ``DEFAULT_WEIGHTS``).
        replan_every: optimize the plan every this many env steps and execute the plan's
            next actions in between (1: replan at every step).
        noslip_iterations: the planning model's ``opt.noslip_iterations`` (None: the env's,
            20 for Adroit). The planning model is a copy of the env's model (physics
            overrides included); only this solver setting may differ.
        hold_when_solved: when > 0, stop planning once the live state has met the task's
            per-step success test (`TaskReward.solved`) on this many consecutive steps and
            repeat the last action (hold the posture) for as long as it keeps meeting it;
            planning resumes when it does not. 0: always plan.
        plan_task: plan in the physics of this task (e.g. ``hammer`` while acting in
            ``hammer-mass1``) instead of the attached env's own — a diagnostic for asking
            whether a domain shift matters to the planner (the episode's layout, written
            into the model at reset, is copied over). None (default): the env's own model.
    """

    horizon: int = 16
    n_samples: int = 32
    n_iterations: int = 1
    noise_std: float = 0.3
    noise_beta: float = 0.5
    temperature: float = 0.1
    gamma: float = 1.0
    reward: str = "shaped"
    reward_weights: dict[str, float] | None = None
    replan_every: int = 1
    noslip_iterations: int | None = None
    hold_when_solved: int = 0
    plan_task: str | None = None

    def __post_init__(self) -> None:
        hold = self.hold_when_solved
        if isinstance(hold, bool) or not isinstance(hold, int | np.integer) or hold < 0:
            raise ValueError(f"MPPIConfig.hold_when_solved must be an int >= 0, got {hold!r}")
        for name in ("horizon", "n_samples", "n_iterations", "replan_every"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
                raise ValueError(f"MPPIConfig.{name} must be a positive int, got {value!r}")
        if self.n_samples < 2:
            raise ValueError(f"MPPIConfig.n_samples must be >= 2, got {self.n_samples}")
        if not self.noise_std > 0:
            raise ValueError(f"MPPIConfig.noise_std must be > 0, got {self.noise_std!r}")
        if not 0 <= self.noise_beta < 1:
            raise ValueError(f"MPPIConfig.noise_beta must be in [0, 1), got {self.noise_beta!r}")
        if not self.temperature > 0:
            raise ValueError(f"MPPIConfig.temperature must be > 0, got {self.temperature!r}")
        if not 0 < self.gamma <= 1:
            raise ValueError(f"MPPIConfig.gamma must be in (0, 1], got {self.gamma!r}")
        if self.reward not in ("shaped", "env"):
            raise ValueError(f"MPPIConfig.reward must be 'shaped' or 'env', got {self.reward!r}")
        if self.plan_task is not None:
            from dtail.envs import get_task

            get_task(self.plan_task)  # raises for an unknown name, with close matches
        if self.replan_every > self.horizon:
            raise ValueError(
                f"MPPIConfig.replan_every ({self.replan_every}) must not exceed the horizon "
                f"({self.horizon})"
            )
        ns = self.noslip_iterations
        if ns is not None and (
            isinstance(ns, bool) or not isinstance(ns, int | np.integer) or ns < 0
        ):
            raise ValueError(
                f"MPPIConfig.noslip_iterations must be None or an int >= 0, got {ns!r}"
            )


class TaskReward:
    """A per-step reward computed from MuJoCo states (a batch of qpos / qvel).

    Subclasses set `needs` (which positions they read) in `bind` and compute rewards in
    `__call__` from ``(N, 3)`` position arrays, ``qpos (N, nq)`` and ``qvel (N, nv)``.
    """

    #: Weights of the shaped reward (subclasses); `weights` overrides them by name.
    DEFAULT_WEIGHTS: Mapping[str, float] = {}

    def __init__(self, kind: str, weights: Mapping[str, float] | None = None) -> None:
        if kind not in ("shaped", "env"):
            raise ValueError(f"reward kind must be 'shaped' or 'env', got {kind!r}")
        self.kind = kind
        unknown = set(weights or {}) - set(self.DEFAULT_WEIGHTS)
        if unknown:
            raise ValueError(
                f"{type(self).__name__}: unknown weight(s) {sorted(unknown)}; "
                f"expected {sorted(self.DEFAULT_WEIGHTS)}"
            )
        self.weights = {**self.DEFAULT_WEIGHTS, **{k: float(v) for k, v in (weights or {}).items()}}
        self.site_ids: dict[str, int] = {}
        self.body_ids: dict[str, int] = {}

    def bind(self, model: Any) -> None:
        """Resolve the MuJoCo names this reward reads."""
        raise NotImplementedError

    def positions(self, model: Any, scratch: Any, qpos: NDArray[np.float64]) -> dict[str, Any]:
        """World positions of the bound sites and bodies for each row of ``qpos``."""
        import mujoco

        n = qpos.shape[0]
        out = {name: np.empty((n, 3)) for name in (*self.site_ids, *self.body_ids)}
        sites = list(self.site_ids.items())
        bodies = list(self.body_ids.items())
        for i in range(n):
            scratch.qpos[:] = qpos[i]
            mujoco.mj_kinematics(model, scratch)
            for name, sid in sites:
                out[name][i] = scratch.site_xpos[sid]
            for name, bid in bodies:
                out[name][i] = scratch.xpos[bid]
        return out

    def __call__(
        self, pos: Mapping[str, NDArray[np.float64]], qpos: NDArray[Any], qvel: NDArray[Any]
    ) -> NDArray[np.float64]:
        raise NotImplementedError

    def solved(self, pos: Mapping[str, NDArray[np.float64]], qpos: NDArray[Any]) -> NDArray[Any]:
        """The env's per-step success test (``info["success"]``) for each row."""
        raise NotImplementedError


class DoorReward(TaskReward):
    """Door opening reward.

    ``"env"``: the shipped AdroitHandDoor-v1 dense reward, ``+0.1·‖palm − handle‖ −
    0.1·(hinge − 1.57)² − 1e-5·‖qvel‖² + 2·[hinge > 0.2] + 8·[hinge > 1.0] + 10·[hinge >
    1.35]``. ``"shaped"``: ``−reach·‖palm − handle‖ + latch·clip(latch angle, 0, 1) +
    hinge·(hinge angle)`` plus the same hinge bonuses and velocity penalty (reach towards
    the handle, turn the latch, swing the door). Weights: `DEFAULT_WEIGHTS`.
    """

    DEFAULT_WEIGHTS: Mapping[str, float] = {"reach": 3.0, "latch": 1.0, "hinge": 10.0}

    def bind(self, model: Any) -> None:
        import mujoco

        def jid(name: str) -> int:
            joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
            return int(model.jnt_qposadr[joint])

        self.site_ids = {
            "palm": mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "S_grasp"),
            "handle": mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "S_handle"),
        }
        self.hinge, self.latch = jid("door_hinge"), jid("latch")

    def __call__(
        self, pos: Mapping[str, NDArray[np.float64]], qpos: NDArray[Any], qvel: NDArray[Any]
    ) -> NDArray[np.float64]:
        w = self.weights
        dist = np.linalg.norm(pos["palm"] - pos["handle"], axis=-1)
        hinge = qpos[:, self.hinge]
        bonus = 2.0 * (hinge > 0.2) + 8.0 * (hinge > 1.0) + 10.0 * (hinge > 1.35)
        vel = 1e-5 * np.sum(qvel**2, axis=-1)
        if self.kind == "env":
            return 0.1 * dist - 0.1 * (hinge - 1.57) ** 2 - vel + bonus
        latch = np.clip(qpos[:, self.latch], 0.0, 1.0)
        return -w["reach"] * dist + w["latch"] * latch + w["hinge"] * hinge - vel + bonus

    def solved(self, pos: Mapping[str, NDArray[np.float64]], qpos: NDArray[Any]) -> NDArray[Any]:
        """AdroitHandDoor's ``success``: door hinge angle ≥ 1.35 rad."""
        del pos
        return qpos[:, self.hinge] >= 1.35


class HammerReward(TaskReward):
    """Hammering reward.

    ``"env"``: the shipped AdroitHandHammer-v1 dense reward, ``+0.1·‖palm − hammer‖ −
    ‖head − nail‖ − 10·‖nail − goal‖ − 0.01·‖qvel‖ + 2·[hammer and head above 0.04] +
    25·[‖nail − goal‖ < 0.02] + 75·[‖nail − goal‖ < 0.01]``. ``"shaped"``: ``−reach·‖palm −
    hammer‖ − strike·‖head − nail‖ − goal·‖nail − goal‖ + lift·clip(z_hammer − rest_z, 0,
    lift_cap)`` with the same bonuses and velocity penalty. Weights: `DEFAULT_WEIGHTS`.
    """

    DEFAULT_WEIGHTS: Mapping[str, float] = {
        "reach": 3.0,
        "strike": 2.0,
        "goal": 10.0,
        "lift": 30.0,
        "lift_cap": 0.1,
        "rest_z": 0.027,  # the hammer's height lying on the table
    }

    def bind(self, model: Any) -> None:
        import mujoco

        self.site_ids = {
            "palm": mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "S_grasp"),
            "head": mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "tool"),
            "nail": mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "S_target"),
            "goal": mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "nail_goal"),
        }
        self.body_ids = {"hammer": mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "Object")}

    def __call__(
        self, pos: Mapping[str, NDArray[np.float64]], qpos: NDArray[Any], qvel: NDArray[Any]
    ) -> NDArray[np.float64]:
        w = self.weights
        reach = np.linalg.norm(pos["palm"] - pos["hammer"], axis=-1)
        strike = np.linalg.norm(pos["head"] - pos["nail"], axis=-1)
        goal = np.linalg.norm(pos["nail"] - pos["goal"], axis=-1)
        lifted = (pos["hammer"][:, 2] > 0.04) & (pos["head"][:, 2] > 0.04)
        bonus = 2.0 * lifted + 25.0 * (goal < 0.02) + 75.0 * (goal < 0.01)
        vel = 1e-2 * np.linalg.norm(qvel, axis=-1)
        if self.kind == "env":
            return 0.1 * reach - strike - 10.0 * goal - vel + bonus
        height = np.clip(pos["hammer"][:, 2] - w["rest_z"], 0.0, w["lift_cap"])
        return (
            -w["reach"] * reach
            - w["strike"] * strike
            - w["goal"] * goal
            + w["lift"] * height
            - vel
            + bonus
        )

    def solved(self, pos: Mapping[str, NDArray[np.float64]], qpos: NDArray[Any]) -> NDArray[Any]:
        """AdroitHandHammer's ``success``: the nail head within 0.01 of its goal."""
        del qpos
        return np.linalg.norm(pos["nail"] - pos["goal"], axis=-1) < 0.01


@functools.cache
def _model_of(task: str) -> Any:
    """The MuJoCo model of ``task`` (its physics overrides applied), built once."""
    from dtail.envs import make_env

    env = make_env(task, seed=0)
    model = env.unwrapped.model
    env.close()
    return model


def _reward_for(task: str, kind: str, weights: Mapping[str, float] | None) -> TaskReward:
    if task == "door":
        return DoorReward(kind, weights)
    if task == "hammer":
        return HammerReward(kind, weights)
    raise ValueError(f"no MPC reward for task {task!r}; MPC supports {', '.join(_BASE_TASKS)}")


class MPPIExpert:
    """MPPI over copies of the MuJoCo state of an attached Adroit env (module docstring).

    Args:
        task: ``door``, ``hammer`` or a variant of them (``door-friction4``…).
        config: planner settings.
        seed: seeds the planner's noise; episode k after construction uses
            ``np.random.default_rng([seed, k])``, so a collection is reproducible.

    Attributes:
        kind: ``"mpc"``.
        plan_seconds: wall time spent planning since construction.
    """

    kind = "mpc"

    def __init__(self, task: str, *, config: MPPIConfig | None = None, seed: int = 0) -> None:
        from dtail.envs import get_task

        entry = get_task(task)
        base = entry.variant_of or entry.name
        self.task = task
        self.config = config or MPPIConfig()
        self.seed = int(seed)
        self.reward = _reward_for(base, self.config.reward, self.config.reward_weights)
        self._env: Any = None
        self._episodes = 0
        self.plan_seconds = 0.0
        self.rng = np.random.default_rng([self.seed, 0])

    def __repr__(self) -> str:
        return f"MPPIExpert(task={self.task!r}, config={self.config}, seed={self.seed})"

    def attach(self, env: Any) -> None:
        """Plan from ``env``'s simulator state from now on (call after each reset)."""
        import mujoco

        base = adroit_base(
            env, "MPPIExpert", ("model", "data", "frame_skip", "act_mean", "act_rng")
        )
        self._env = base
        self.model, self.data = base.model, base.data
        # The planning model: a copy of the env's model (so physics overrides and the
        # per-episode randomization written into the model at reset are both included).
        self.plan_model = copy.copy(self.model)
        if self.config.plan_task is not None:
            self.plan_model = copy.copy(_model_of(self.config.plan_task))
            if self.plan_model.nq != self.model.nq or self.plan_model.nbody != self.model.nbody:
                raise ValueError(
                    f"MPPIConfig.plan_task={self.config.plan_task!r} has another model "
                    f"structure than the attached env ({self.task!r})"
                )
            self.plan_model.body_pos[:] = self.model.body_pos  # this episode's layout
            self.plan_model.body_quat[:] = self.model.body_quat
        if self.config.noslip_iterations is not None:
            self.plan_model.opt.noslip_iterations = int(self.config.noslip_iterations)
        self.frame_skip = int(base.frame_skip)
        self.act_mean = np.asarray(base.act_mean, dtype=np.float64)
        self.act_rng = np.asarray(base.act_rng, dtype=np.float64)
        self.scratch = mujoco.MjData(self.model)
        self.rollout_data = mujoco.MjData(self.plan_model)
        self.state_spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        self.state_size = mujoco.mj_stateSize(self.model, self.state_spec)
        self.reward.bind(self.model)
        cfg = self.config
        nstep = cfg.horizon * self.frame_skip
        self._models = [self.plan_model] * cfg.n_samples
        self._state0 = np.empty((cfg.n_samples, self.state_size))
        self._states = np.empty((cfg.n_samples, nstep, self.state_size))
        self._sensors = np.empty((cfg.n_samples, nstep, self.model.nsensordata))
        self._steps = 0  # env steps since attach
        self._solved_run = 0  # consecutive steps the live state has met the success test
        self._last_action: NDArray[np.float64] | None = None
        nq, nv = self.model.nq, self.model.nv
        self._qpos = slice(1, 1 + nq)  # full-physics state: time, qpos, qvel, act, ...
        self._qvel = slice(1 + nq, 1 + nq + nv)
        # The nominal plan starts by holding the current posture (position actuators).
        joints = self.model.actuator_trnid[:, 0]
        hold = (self.data.qpos[self.model.jnt_qposadr[joints]] - self.act_mean) / self.act_rng
        self.nominal = np.tile(np.clip(hold, -1.0, 1.0), (self.config.horizon, 1))
        self.rng = np.random.default_rng([self.seed, self._episodes])
        self._episodes += 1

    def _noise(self) -> NDArray[np.float64]:
        cfg = self.config
        nu = self.nominal.shape[1]
        white = self.rng.standard_normal((cfg.n_samples, cfg.horizon, nu))
        noise = np.empty_like(white)
        noise[:, 0] = white[:, 0]
        scale = np.sqrt(1.0 - cfg.noise_beta**2)
        for t in range(1, cfg.horizon):
            noise[:, t] = cfg.noise_beta * noise[:, t - 1] + scale * white[:, t]
        noise *= cfg.noise_std
        noise[0] = 0.0  # the nominal sequence itself
        return noise

    def _returns(self, actions: NDArray[np.float64]) -> Any:
        import mujoco.rollout

        cfg = self.config
        ctrl = self.act_mean + actions * self.act_rng
        ctrl = np.repeat(ctrl, self.frame_skip, axis=1)
        # Inputs are built here with the shapes rollout expects, so its checks are skipped.
        mujoco.rollout.rollout(
            self._models,
            [self.rollout_data],
            self._state0,
            ctrl,
            nstep=ctrl.shape[1],
            skip_checks=True,
            state=self._states,
            sensordata=self._sensors,
        )
        after = self._states[:, self.frame_skip - 1 :: self.frame_skip]  # after each env step
        flat = after.reshape(-1, after.shape[-1])
        qpos, qvel = flat[:, self._qpos], flat[:, self._qvel]
        pos = self.reward.positions(self.model, self.scratch, qpos)
        rewards = self.reward(pos, qpos, qvel).reshape(cfg.n_samples, cfg.horizon)
        discounts = cfg.gamma ** np.arange(cfg.horizon)
        return rewards @ discounts

    def plan(self) -> NDArray[np.float64]:
        """Improve the nominal plan from the current simulator state; return its first action."""
        import time

        import mujoco

        if self._env is None:
            raise RuntimeError("MPPIExpert.plan: call attach(env) after env.reset() first")
        start = time.perf_counter()
        cfg = self.config
        if cfg.hold_when_solved:
            qpos = self.data.qpos[None, :]
            solved = bool(
                self.reward.solved(self.reward.positions(self.model, self.scratch, qpos), qpos)[0]
            )
            self._solved_run = self._solved_run + 1 if solved else 0
            if self._solved_run >= cfg.hold_when_solved and self._last_action is not None:
                self._steps += 1
                self.plan_seconds += time.perf_counter() - start
                return self._last_action.copy()
        if self._steps % cfg.replan_every == 0:
            mujoco.mj_getState(self.model, self.data, self._state0[0], self.state_spec)
            self._state0[1:] = self._state0[0]
            for _ in range(cfg.n_iterations):
                noise = self._noise()
                actions = np.clip(self.nominal[None] + noise, -1.0, 1.0)
                returns = self._returns(actions)
                spread = float(returns.max() - returns.min())
                scaled = (returns - returns.max()) / (spread + 1e-9)
                weights = np.exp(scaled / cfg.temperature)
                weights /= weights.sum()
                self.nominal = np.einsum("k,khu->hu", weights, actions)
        self._steps += 1
        action = self.nominal[0].copy()
        self.nominal = np.concatenate([self.nominal[1:], self.nominal[-1:]], axis=0)
        self._last_action = action
        self.plan_seconds += time.perf_counter() - start
        return action

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float32], None]:
        """The planned action for the attached env's current state (SB3-style signature).

        ``observation`` is not used: the planner reads the full simulator state (which the
        observation does not contain). ``deterministic`` is ignored; the planner's noise is
        seeded (class docstring).

        Raises:
            RuntimeError: no env attached (`attach`).
        """
        del observation, state, episode_start, deterministic
        return self.plan().astype(np.float32), None


def mpc_tasks() -> tuple[str, ...]:
    """Base tasks with an MPC expert (their variants work too)."""
    return _BASE_TASKS


def _tuned() -> dict[str, Any]:
    from dtail.experts.settings import tuned_file

    return tuned_file("mpc")


def mpc_settings(name: str, **overrides: Any) -> MPPIConfig:
    """The tuned `MPPIConfig` of task ``name`` (or its base task), with ``overrides``.

    Raises:
        ValueError: a task without an MPC expert, or unknown / invalid settings.
    """
    from dtail.envs import get_task

    entry = get_task(name)
    base = entry.variant_of or entry.name
    if base not in _BASE_TASKS:
        raise ValueError(
            f"no MPC expert for {name!r}; MPC supports {', '.join(_BASE_TASKS)} and their "
            "variants (door-friction4, hammer-mass1)"
        )
    data = _tuned()
    values = dict(data["default"])
    values.update((data.get("tasks") or {}).get(base) or {})
    values.update(overrides)
    known = set(MPPIConfig.__dataclass_fields__)
    unknown = set(values) - known
    if unknown:
        raise ValueError(f"unknown MPC setting(s) {sorted(unknown)}; expected {sorted(known)}")
    return MPPIConfig(**values)


def mpc_expert(name: str, *, seed: int, **overrides: Any) -> MPPIExpert:
    """An `MPPIExpert` for ``name`` with its tuned settings (``tuned/mpc.yaml``).

    Args:
        name: ``door``, ``hammer`` or a variant.
        seed: seeds the planner noise.
        **overrides: `MPPIConfig` fields, e.g. ``n_samples=64``.
    """
    return MPPIExpert(name, config=mpc_settings(name, **overrides), seed=seed)
