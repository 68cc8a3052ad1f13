"""Alignment task sets for GAMA-PA (`dtail.baselines.gama`): tasks other than the target
task that *both* domains of a Table 3.3 pair can do, demonstrated in both by cheap scripted
controllers driving the real envs (seconds, no RL; generated per run, not cached).

Every task acts on the domain's *primary angle*: the pendulum's angle, CartPole's pole
angle, the Acrobot's first link. Two kinds:

- ``lean(θ₀)``: bring the primary angle near upright to the offset θ₀ and hold it there
  (pendulum: PD with gravity compensation from a start near the top; CartPole: PD on the
  pole angle's error, bang-bang for Discrete(2) — the cart accelerates to hold the lean);
- ``swing(A)``: oscillate the primary angle with amplitude A (pendulum and Acrobot: energy
  pumping around the bottom up to the energy of amplitude A, braking above it; CartPole: PD
  tracking of ``A sin(2π t / 50)`` around upright — the pole cannot swing down).

Per pair (`ALIGNMENT_PAIRS`), the tasks whose state regions correspond: Pendulum ↔ CartPole
lean ±0.1 rad near the top (the balancing regime the zero-shot CartPole policy acts in);
Pendulum ↔ Acrobot swing 0.5 / 1.0 rad around the bottom (the swing-up regime); Acrobot ↔
CartPole swing with a small / a large amplitude (Acrobot 0.5 / 1.0 rad, CartPole 0.05 /
0.1 rad). None is the target task (swing up and balance; balance from the start; reach the
line).

The Adroit pairs of Table 3.4 (Door → Door (friction 4), Hammer → Hammer (mass 1)) have the
same spaces in both domains; their tasks are the first part of the target task, done by each
domain's own scripted expert (`dtail.experts.adroit_expert`, built in its own model) and then
held: ``grasp`` (reach the door handle and close the hand on it) and ``open:<θ>`` (also turn
the latch and pull the door to a hinge angle of θ rad; it coasts on to ≈ 0.8 rad, well short
of the 1.35 rad of success), the arm then kept where it is, on the door; ``lift:<h>`` (grasp
the hammer and raise it h m, 3 or 5 cm: the expert gets there by step 12–19, before any
strike, ≥ step 23), its last action then held, on the hammer. See
docs/baselines.md, "GAMA-PA".
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from dtail.data import Demonstrations, Domain, Trajectory

__all__ = [
    "ALIGNMENT_PAIRS",
    "AlignmentSet",
    "AlignmentTask",
    "alignment_set",
    "scripted_demos",
]


@dataclass(frozen=True)
class AlignmentTask:
    """One alignment task: its name and its demonstrations in both domains."""

    name: str
    expert_demos: Demonstrations
    """Demonstrations in the expert domain x."""
    learner_demos: Demonstrations
    """Demonstrations in the learner domain y."""


@dataclass(frozen=True)
class AlignmentSet:
    """An alignment task set of one (expert domain, learner domain) pair."""

    expert: str
    """The expert domain's task name, e.g. ``"pendulum"``."""
    learner: str
    """The learner domain's task name, e.g. ``"cartpole"``."""
    tasks: tuple[AlignmentTask, ...]

    @classmethod
    def from_pairs(
        cls, pairs: Sequence[tuple[Demonstrations, Demonstrations]], *, names: Sequence[str] = ()
    ) -> AlignmentSet:
        """A set from ``(x demos, y demos)`` pairs; the domains are the demos' task names."""
        if len(pairs) == 0:
            raise ValueError("an alignment task set needs at least one task, got none")
        tasks = []
        for i, pair in enumerate(pairs):
            if len(pair) != 2 or not all(isinstance(d, Demonstrations) for d in pair):
                raise TypeError(
                    f"alignment task {i} must be a pair (x-domain Demonstrations, y-domain "
                    f"Demonstrations), got {type(pair).__name__}"
                )
            name = names[i] if i < len(names) else f"task{i}"
            tasks.append(AlignmentTask(name, pair[0], pair[1]))
        xs = {t.expert_demos.task for t in tasks}
        ys = {t.learner_demos.task for t in tasks}
        if len(xs) != 1 or len(ys) != 1:
            raise ValueError(
                "every alignment task must have its x demonstrations in one domain and its y "
                f"demonstrations in one other; got x tasks {sorted(map(str, xs))}, y tasks "
                f"{sorted(map(str, ys))}"
            )
        return cls(str(xs.pop()), str(ys.pop()), tuple(tasks))


# -- the scripted controllers -------------------------------------------------------------

Controller = Callable[[np.ndarray, int], Any]
"""(observation, step) → env action."""


def _pendulum_lean(theta0: float) -> Controller:
    def act(obs: np.ndarray, t: int) -> Any:
        cos, sin, vel = (float(v) for v in obs)
        theta = np.arctan2(sin, cos)  # 0 at the top
        # θ̈ = 15 sin θ + 3u: cancel gravity, then PD to θ₀
        u = -5.0 * sin - 4.0 * (theta - theta0) - 1.2 * vel
        return np.array([np.clip(u, -2.0, 2.0)], np.float32)

    return act


def _pendulum_swing(amplitude: float) -> Controller:
    target = 15.0 * (1.0 - np.cos(amplitude))

    def act(obs: np.ndarray, t: int) -> Any:
        cos, sin, vel = (float(v) for v in obs)
        phi = np.arctan2(-sin, -cos)  # 0 at the bottom
        energy = 0.5 * vel**2 + 15.0 * (1.0 - np.cos(phi))
        u = 0.5 * (target - energy) * np.sign(vel if vel != 0 else 1.0)
        return np.array([np.clip(u, -2.0, 2.0)], np.float32)

    return act


def _cartpole_law(theta_ref: Callable[[int], tuple[float, float]], discrete: bool) -> Controller:
    def act(obs: np.ndarray, t: int) -> Any:
        _x, x_dot, theta, theta_dot = (float(v) for v in obs)
        ref, ref_dot = theta_ref(t)
        u = 10.0 * (theta - ref) + 2.0 * (theta_dot - ref_dot) + 0.05 * x_dot
        if discrete:
            return np.int64(u > 0)
        return np.array([np.clip(u, -1.0, 1.0)], np.float32)

    return act


def _cartpole_lean(theta0: float, discrete: bool) -> Controller:
    return _cartpole_law(lambda t: (theta0, 0.0), discrete)


def _cartpole_swing(amplitude: float, discrete: bool) -> Controller:
    w = 2.0 * np.pi / 50.0  # one period per 50 steps (1 s)

    def ref(t: int) -> tuple[float, float]:
        return amplitude * np.sin(w * t), amplitude * w / 0.02 * np.cos(w * t)

    return _cartpole_law(ref, discrete)


def _acrobot_swing(amplitude: float) -> Controller:
    target = 1.0 - np.cos(amplitude)

    def act(obs: np.ndarray, t: int) -> Any:
        c1, _s1, _, _, v1, v2 = (float(v) for v in obs)
        # an energy index of the first link (0 at rest hanging down)
        energy = (1.0 - c1) + 0.05 * v1**2
        if abs(energy - target) < 0.05 * target:
            return np.int64(1)  # no torque: at the energy of amplitude A
        pump = energy < target
        # pump (tests/agents/acrobot_controller.py) below that energy, brake above it
        return np.int64(2 if (v2 > 0) == pump else 0)

    return act


def _start_pendulum(env: Any, rng: np.random.Generator, *, top: bool) -> np.ndarray:
    base = 0.0 if top else np.pi
    u = env.unwrapped
    u.state = np.array([base + rng.uniform(-0.1, 0.1), rng.uniform(-0.2, 0.2)])
    return np.asarray(u._get_obs(), np.float32)


Done = Callable[[Any], Callable[[], bool]]
"""(the attached Adroit expert) → "is the task done?", read after each of its actions."""


def _adroit_until(domain: str, done: Done, *, freeze: bool) -> Callable[[Any], Controller]:
    """Per episode: `domain`'s own Adroit expert, attached to the env after its reset, until
    `done` holds after an action; then the pose is held: with `freeze`, the door expert's
    `hold_action` (the arm kept where it is), else that last action (the hammer expert's
    actions are joint targets already)."""
    from dtail.experts import adroit_expert

    expert = adroit_expert(domain)

    def start(env: Any) -> Controller:
        expert.attach(env)
        finished = done(expert)
        held: Any = None

        def act(obs: np.ndarray, t: int) -> Any:
            nonlocal held
            if held is not None:
                return expert.hold_action() if freeze else held
            action, _ = expert.predict(obs)
            if finished():
                held = action
            return action

        return act

    return start


def _fixed(controller: Controller) -> Callable[[Any], Controller]:
    return lambda env: controller


@dataclass(frozen=True)
class _Spec:
    domain: str
    controller: Callable[[Any], Controller]
    """The episode's controller, made from the env after its reset (the Adroit experts read
    its model; the classic controllers are `_fixed`)."""
    steps: int
    start: Callable[[Any, np.random.Generator], np.ndarray] | None = None


def _adroit_spec(domain: str, kind: str, value: str) -> _Spec | None:
    from dtail.envs import get_task

    entry = get_task(domain)
    base = entry.variant_of or entry.name
    if base == "door" and kind == "grasp" and not value:
        return _Spec(domain, _adroit_until(domain, _grasped, freeze=True), 120)
    if base == "door" and kind == "open":
        return _Spec(domain, _adroit_until(domain, _door_at(float(value)), freeze=True), 160)
    if base == "hammer" and kind == "lift":
        return _Spec(domain, _adroit_until(domain, _hammer_up(float(value)), freeze=False), 80)
    return None


def _grasped(expert: Any) -> Callable[[], bool]:
    return lambda: bool(expert.phase == "turn")


def _door_at(angle: float) -> Done:
    return lambda expert: lambda: bool(expert.data.qpos[expert.hinge] >= angle)


def _hammer_up(height: float) -> Done:
    """Done once the hammer is `height` m above where it lay at the episode's start."""

    def done(expert: Any) -> Callable[[], bool]:
        import mujoco

        body = int(mujoco.mj_name2id(expert.model, mujoco.mjtObj.mjOBJ_BODY, "Object"))
        z = expert.data.xpos[body]  # a view: read after each action
        start = float(z[2])
        return lambda: bool(float(z[2]) - start >= height)

    return done


def _specs(domain: str, task: str) -> _Spec:
    kind, _, value = task.partition(":")
    adroit = _adroit_spec(domain, kind, value) if domain not in _CLASSIC else None
    if adroit is not None:
        return adroit
    if domain not in _CLASSIC or not _is_number(value):
        raise ValueError(f"no scripted alignment controller for task {task!r} in domain {domain!r}")
    v = float(value)
    if domain == "pendulum":
        if kind == "lean":
            return _Spec(
                domain, _fixed(_pendulum_lean(v)), 60, lambda e, r: _start_pendulum(e, r, top=True)
            )
        return _Spec(
            domain, _fixed(_pendulum_swing(v)), 100, lambda e, r: _start_pendulum(e, r, top=False)
        )
    if domain in ("cartpole", "cartpole-continuous"):
        discrete = domain == "cartpole"
        if kind == "lean":
            return _Spec(domain, _fixed(_cartpole_lean(v, discrete)), 60)
        return _Spec(domain, _fixed(_cartpole_swing(v, discrete)), 100)
    if domain == "acrobot" and kind == "swing":
        return _Spec(domain, _fixed(_acrobot_swing(v)), 100)
    raise ValueError(f"no scripted alignment controller for task {task!r} in domain {domain!r}")


#: (expert domain, learner domain) → alignment tasks: (name, x task spec, y task spec).
ALIGNMENT_PAIRS: dict[tuple[str, str], tuple[tuple[str, str, str], ...]] = {
    ("pendulum", "cartpole"): (
        ("lean-left", "lean:-0.1", "lean:-0.1"),
        ("lean-right", "lean:0.1", "lean:0.1"),
    ),
    ("pendulum", "acrobot"): (
        ("swing-low", "swing:0.5", "swing:0.5"),
        ("swing-high", "swing:1.0", "swing:1.0"),
    ),
    ("acrobot", "cartpole"): (
        ("swing-low", "swing:0.5", "swing:0.05"),
        ("swing-high", "swing:1.0", "swing:0.1"),
    ),
    ("door", "door-friction4"): (
        ("grasp", "grasp", "grasp"),
        ("open-partway", "open:0.5", "open:0.5"),
    ),
    ("hammer", "hammer-mass1"): (
        ("lift-low", "lift:0.03", "lift:0.03"),
        ("lift-high", "lift:0.05", "lift:0.05"),
    ),
}

_CLASSIC = ("pendulum", "cartpole", "cartpole-continuous", "acrobot")


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def scripted_demos(domain: str, task: str, *, n: int, seed: int) -> Demonstrations:
    """`n` demonstrations of alignment task `task` (``"lean:<θ₀>"`` / ``"swing:<A>"``;
    Adroit: ``"grasp"`` / ``"open:<θ>"`` / ``"lift:<h>"``) in `domain` by its scripted
    controller, each up to the task's step count (or the env's own termination)."""
    from dtail.envs import make_env

    spec = _specs(domain, task)
    env = make_env(domain)
    rng = np.random.default_rng(seed)
    discrete = domain in ("cartpole", "acrobot")
    trajs = []
    try:
        for i in range(n):
            obs, _ = env.reset(seed=seed + i)
            if spec.start is not None:
                obs = spec.start(env, rng)
            controller = spec.controller(env)
            obs_list, acts, rews = [np.asarray(obs, np.float32)], [], []
            term = False
            for t in range(spec.steps):
                a = controller(obs, t)
                obs, r, term, trunc, _ = env.step(a)
                obs_list.append(np.asarray(obs, np.float32))
                acts.append(a)
                rews.append(float(r))
                if term or trunc:
                    break
            trajs.append(
                Trajectory(
                    obs=np.array(obs_list, np.float32),
                    acts=np.array(acts, np.int64 if discrete else np.float32),
                    rews=np.array(rews, np.float32),
                    infos=tuple({} for _ in acts),
                    terminal=bool(term),
                    task=domain,
                    domain=Domain(domain),
                    success=True,
                )
            )
    finally:
        env.close()
    return Demonstrations(trajs, expert=f"scripted {task}", seed=seed)


def alignment_set(expert: str, learner: str, *, n: int = 10, seed: int = 0) -> AlignmentSet:
    """The alignment task set of the pair `expert` → `learner` (`ALIGNMENT_PAIRS`), `n`
    demonstrations per task and domain (named `ValueError` for a pair without one)."""
    key = (str(expert), str(learner))
    if key not in ALIGNMENT_PAIRS:
        raise ValueError(
            f"no alignment task set for the pair {expert} → {learner}; defined for "
            + ", ".join(f"{a} → {b}" for a, b in ALIGNMENT_PAIRS)
        )
    tasks = tuple(
        AlignmentTask(
            name,
            scripted_demos(expert, x_task, n=n, seed=seed + 1000 * k),
            scripted_demos(learner, y_task, n=n, seed=seed + 1000 * k + 500),
        )
        for k, (name, x_task, y_task) in enumerate(ALIGNMENT_PAIRS[key])
    )
    return AlignmentSet(expert, learner, tasks)
