"""A reference-replay expert for the Adroit ``hammer`` task (and its variants).

The hammer's initial state is fixed; only the nail board's height (``body_pos`` z of
``nail_board``, uniform in [0.10, 0.25] m) changes between episodes. And the Adroit
actuators are position servos, so an action sequence is a sequence of joint targets, which
the servos follow the same way whatever the board's height. A successful open-loop action
sequence therefore keeps working over a band of board heights (3–9 cm wide, measured), and
a few of them cover the whole range.

`AdroitHammerExpert` carries a small library of such *reference* action sequences per task
(``dtail/experts/data/hammer_references.npz``: made once offline, in each task's own model,
by the MPPI planner `dtail.experts.MPPIExpert` at chosen board heights or by a
cross-entropy search from one of its sequences — ``benchmarks/hammer_references.py``
rebuilds it, docs/experts.md says how it was made). At
`attach` (after each reset) it reads the board height from the env's own model and orders
the references by how well their measured band covers it; with ``verify`` (default) it
simulates each candidate in a copy of the env's own simulator state (``mj_copyData``, the
env's ``frame_skip`` steps per action, ``ctrl = act_mean + a · act_rng`` as the env maps
actions) and keeps the first that holds the nail at its goal for ``min_success_steps``
steps. If none does, it tries up to ``search_tries`` random constant offsets of the arm and
wrist targets (std ``search_std``, from step ``search_from``) on the best candidate and keeps
the best. Then it replays the chosen sequence (the last action is held after its end).

MuJoCo is deterministic, so the simulated episode is the episode the env then runs. The
observation is not used (the simulator is read), and a shifted model (``hammer-mass1`` or
any ``physics=``) is simulated and acted in as it is. An episode costs one to a few
simulated episodes (≈ 0.1 s each) plus its 200 env steps.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dtail.experts.adroit import adroit_base, merge_params

__all__ = [
    "HAMMER_DEFAULTS",
    "REFERENCES_PATH",
    "AdroitHammerExpert",
    "HammerReference",
    "hammer_references",
    "save_hammer_references",
]

#: The shipped reference library (``benchmarks/hammer_references.py`` makes it).
REFERENCES_PATH = Path(__file__).with_name("data") / "hammer_references.npz"

#: The expert's parameters with their defaults (the tuned values: ``tuned/adroit.yaml``).
HAMMER_DEFAULTS: Mapping[str, float] = {
    "verify": 1.0,  # 1: simulate candidates before acting; 0: replay the best-covering one
    "min_success_steps": 30.0,  # simulated steps with the nail at its goal to accept one
    "search_tries": 30.0,  # random arm / wrist offsets tried when no reference succeeds
    "search_std": 0.1,  # std of those offsets (normalized action units)
    "search_from": 10.0,  # first step the offsets apply to (the grasp before it is kept)
}

#: The nail counts as driven in within this distance of its goal (AdroitHandHammer-v1).
GOAL_TOLERANCE = 0.01

_ARM_WRIST = ("A_ARRx", "A_ARRy", "A_WRJ1", "A_WRJ0")


class HammerReference:
    """One reference action sequence and the board heights it was measured to cover.

    Attributes:
        task: the task whose model it was made and measured in (``hammer``, ``hammer-mass1``).
        board_z: the board height it was made at (m).
        low, high: the band of board heights over which replaying it succeeded (m).
        actions: ``(T, 26)`` float32 normalized actions.
    """

    def __init__(
        self, *, task: str, board_z: float, low: float, high: float, actions: NDArray[Any]
    ) -> None:
        self.task = str(task)
        self.board_z, self.low, self.high = float(board_z), float(low), float(high)
        self.actions = np.asarray(actions, dtype=np.float32)
        if self.actions.ndim != 2 or len(self.actions) == 0:
            raise ValueError(f"HammerReference.actions must be (T, nu), got {self.actions.shape}")

    def __repr__(self) -> str:
        return (
            f"HammerReference(task={self.task!r}, board_z={self.board_z:.3f}, "
            f"band=[{self.low:.3f}, {self.high:.3f}], steps={len(self.actions)})"
        )

    def gap(self, z: float) -> float:
        """How far ``z`` lies outside the covered band (negative inside: minus the margin
        to the nearer edge)."""
        return max(self.low - z, z - self.high)


@functools.cache
def _load(path: str) -> tuple[HammerReference, ...]:
    file = Path(path)
    if not file.is_file():
        raise ValueError(f"no hammer reference library at {file}")
    with np.load(file, allow_pickle=False) as z:
        lengths = z["lengths"]
        return tuple(
            HammerReference(
                task=str(z["tasks"][i]),
                board_z=float(z["board_z"][i]),
                low=float(z["low"][i]),
                high=float(z["high"][i]),
                actions=z["actions"][i, : int(lengths[i])],
            )
            for i in range(len(lengths))
        )


def hammer_references(
    task: str | None = None, *, path: str | Path | None = None
) -> tuple[HammerReference, ...]:
    """The references of the library at ``path`` (default `REFERENCES_PATH`), all of them
    or those made in ``task``'s model."""
    refs = _load(str(path or REFERENCES_PATH))
    return refs if task is None else tuple(r for r in refs if r.task == task)


def save_hammer_references(refs: list[HammerReference], path: str | Path) -> None:
    """Write ``refs`` as a library file (npz; actions padded with their last row)."""
    if not refs:
        raise ValueError("save_hammer_references: no references")
    steps = max(len(r.actions) for r in refs)
    actions = np.stack(
        [np.concatenate([r.actions] + [r.actions[-1:]] * (steps - len(r.actions))) for r in refs]
    )
    np.savez_compressed(
        path,
        tasks=np.array([r.task for r in refs]),
        board_z=np.array([r.board_z for r in refs]),
        low=np.array([r.low for r in refs]),
        high=np.array([r.high for r in refs]),
        lengths=np.array([len(r.actions) for r in refs]),
        actions=actions.astype(np.float32),
    )
    _load.cache_clear()


class AdroitHammerExpert:
    """The reference-replay hammer expert of the module docstring.

    Args:
        task: ``hammer`` or a variant (``hammer-mass1``); its own references are used when
            the library has some, else its base task's.
        params: parameters overriding `HAMMER_DEFAULTS` (unknown names raise).
        references: the references to choose from (default: the library's for ``task``).
        seed: seeds the fallback search; episode k uses ``np.random.default_rng([seed, k])``.

    Attributes:
        kind: ``"adroit"``.
        chosen: after `attach`, ``(reference index, search try or -1, simulated success
            steps)`` of the sequence being replayed (success steps -1 without ``verify``).
        simulated: simulated episodes run since construction.
    """

    kind = "adroit"

    def __init__(
        self,
        task: str,
        *,
        params: Mapping[str, float] | None = None,
        references: tuple[HammerReference, ...] | None = None,
        seed: int = 0,
    ) -> None:
        from dtail.envs import get_task

        entry = get_task(task)
        base = entry.variant_of or entry.name
        if base != "hammer":
            raise ValueError(f"AdroitHammerExpert is for hammer and its variants, not {task!r}")
        self.task = task
        self.params = merge_params("AdroitHammerExpert", HAMMER_DEFAULTS, params)
        p = self.params
        if p["verify"] not in (0.0, 1.0):
            raise ValueError(f"AdroitHammerExpert: verify must be 0 or 1, got {p['verify']}")
        for name, low in (("min_success_steps", 1.0), ("search_tries", 0.0), ("search_from", 0.0)):
            if p[name] < low or p[name] != int(p[name]):
                raise ValueError(
                    f"AdroitHammerExpert: {name} must be an integer >= {low:.0f}, got {p[name]}"
                )
        if not p["search_std"] > 0:
            raise ValueError(f"AdroitHammerExpert: search_std must be > 0, got {p['search_std']}")
        if references is None:
            references = hammer_references(task) or hammer_references(base)
        if not references:
            raise ValueError(f"AdroitHammerExpert: no references for {task!r} in the library")
        self.references = tuple(references)
        self.seed = int(seed)
        self._env: Any = None
        self._episodes = 0
        self.simulated = 0
        self.chosen: tuple[int, int, int] | None = None
        self.phase = "unattached"

    def __repr__(self) -> str:
        return (
            f"AdroitHammerExpert(task={self.task!r}, references={len(self.references)}, "
            f"params={self.params})"
        )

    def attach(self, env: Any) -> None:
        """Choose the sequence for ``env``'s current episode (call after each reset)."""
        import mujoco

        base = adroit_base(
            env,
            "AdroitHammerExpert",
            ("model", "data", "act_mean", "act_rng", "frame_skip"),
            "Adroit hammer env",
        )
        m = base.model
        ids = {}
        for kind, name in (
            (mujoco.mjtObj.mjOBJ_BODY, "nail_board"),
            (mujoco.mjtObj.mjOBJ_SITE, "S_target"),
            (mujoco.mjtObj.mjOBJ_SITE, "nail_goal"),
        ):
            ids[name] = int(mujoco.mj_name2id(m, kind, name))
            if ids[name] < 0:
                raise TypeError(f"AdroitHammerExpert: the env's model has no {name!r}")
        self._env = base
        self.model, self.data = m, base.data
        self.act_mean = np.asarray(base.act_mean, dtype=np.float64)
        self.act_rng = np.asarray(base.act_rng, dtype=np.float64)
        self.frame_skip = int(base.frame_skip)
        spec = getattr(env, "spec", None)
        self.horizon = int(getattr(spec, "max_episode_steps", None) or 200)
        self._nail, self._goal = ids["S_target"], ids["nail_goal"]
        self.board_z = float(m.body_pos[ids["nail_board"], 2])
        names = [m.actuator(i).name for i in range(m.nu)]
        self._offset_mask = np.array([n in _ARM_WRIST for n in names])
        self.rng = np.random.default_rng([self.seed, self._episodes])
        self._episodes += 1
        self.plan, self.chosen = self._choose()
        self.t = 0
        self.phase = "replay"

    def _order(self) -> list[int]:
        return sorted(
            range(len(self.references)), key=lambda i: self.references[i].gap(self.board_z)
        )

    def simulate(self, actions: NDArray[Any], *, stop_at: int | None = None) -> int:
        """Steps with the nail at its goal when ``actions`` (then its last one held) run
        from the attached env's current state for the episode's horizon, in a copy of its
        simulator (the env is not touched); stops counting at ``stop_at``."""
        import copy

        import mujoco

        m = self.model
        sim = copy.copy(self.data)  # mj_copyData: the full simulator state, warm start too
        ctrl = self.act_mean + np.clip(actions, -1.0, 1.0) * self.act_rng
        count = 0
        for t in range(self.horizon):
            sim.ctrl[:] = ctrl[min(t, len(ctrl) - 1)]
            mujoco.mj_step(m, sim, nstep=self.frame_skip)
            gap = sim.site_xpos[self._nail] - sim.site_xpos[self._goal]
            if float(np.sqrt(gap @ gap)) < GOAL_TOLERANCE:
                count += 1
                if stop_at is not None and count >= stop_at:
                    break
        self.simulated += 1
        return count

    def _choose(self) -> tuple[NDArray[np.float32], tuple[int, int, int]]:
        p = self.params
        order = self._order()
        if not p["verify"]:
            return self.references[order[0]].actions, (order[0], -1, -1)
        need = int(p["min_success_steps"])
        best_steps, best_ref = -1, order[0]
        for i in order:
            steps = self.simulate(self.references[i].actions, stop_at=need)
            if steps >= need:
                return self.references[i].actions, (i, -1, steps)
            if steps > best_steps:
                best_steps, best_ref = steps, i
        # No reference succeeds here: constant arm / wrist offsets on the best one.
        base_actions = self.references[best_ref].actions
        best_plan, best_try = base_actions, -1
        start = int(p["search_from"])
        for k in range(int(p["search_tries"])):
            offset = self.rng.normal(0.0, p["search_std"], size=int(self._offset_mask.sum()))
            plan = base_actions.copy()
            plan[start:, self._offset_mask] += offset.astype(np.float32)
            plan = np.clip(plan, -1.0, 1.0)
            steps = self.simulate(plan, stop_at=need)
            if steps > best_steps:  # ties keep the earlier (unperturbed first) plan
                best_steps, best_plan, best_try = steps, plan, k
            if steps >= need:
                break
        return best_plan, (best_ref, best_try, best_steps)

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float32], None]:
        """The chosen sequence's next action (SB3 signature; ``observation`` is not used and
        the expert is deterministic given its seed).

        Raises:
            RuntimeError: no env attached (`attach`).
        """
        del observation, state, episode_start, deterministic
        if self._env is None:
            raise RuntimeError(
                "AdroitHammerExpert.predict: call attach(env) after env.reset() first"
            )
        action = self.plan[min(self.t, len(self.plan) - 1)].copy()
        self.t += 1
        return action, None
