"""Makes the hammer reference library of `dtail.experts.AdroitHammerExpert`.

    python benchmarks/hammer_references.py --task hammer --refs 0.2252:100,0.124:102 \
        --out refs_hammer.npz                    # MPPI at those board heights, then bands
    python benchmarks/hammer_references.py --task hammer-mass1 --search 0.18 \
        --search-base refs_mass1.npz:0 --out cem_mass1.npz  # CEM from a reference
    python benchmarks/hammer_references.py --merge refs_hammer.npz refs_mass1.npz \
        --out dtail/experts/data/hammer_references.npz
    python benchmarks/hammer_references.py --bands dtail/experts/data/hammer_references.npz

For each ``z:seed`` of ``--refs``: reset the task's env, set the nail board's height to z,
run the MPPI planner (`dtail.experts.mpc_expert`, the tuned settings of ``tuned/mpc.yaml``,
``hold_when_solved`` 0, planner seed ``seed``) until the nail has been at its goal for 30
steps (a failure after 200 steps is reported and dropped), and keep its actions. Then
replay each kept sequence open loop over a grid of board heights (``--step``, 0.0025 m, in
[0.10, 0.25]) in the same task's model and record the contiguous band around z where it
keeps the nail at its goal for at least 30 steps. ``--search z,...`` instead looks for a
sequence at each z with a cross-entropy search over arm / wrist offsets of the reference
``--search-base FILE:INDEX`` (`search_reference`, seed round(1000 z)) and measures its band
the same way. Single process, one thread.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np

LOW, HIGH = 0.10, 0.25
NEED = 30


def _env(task: str) -> Any:
    from dtail.envs import make_env

    env = make_env(task, seed=0)
    env.reset(seed=0)
    return env


def _set_board(env: Any, z: float, seed: int) -> Any:
    import mujoco

    obs, _ = env.reset(seed=seed)
    base = env.unwrapped
    base.model.body_pos[base.target_body_id, 2] = z
    mujoco.mj_forward(base.model, base.data)
    return obs


def mppi_reference(task: str, z: float, seed: int) -> np.ndarray | None:
    """MPPI's actions at board height ``z`` until 30 success steps, or None on failure."""
    from dtail.experts.mpc import mpc_expert

    env = _env(task)
    obs = _set_board(env, z, seed)
    expert = mpc_expert(task, seed=seed, hold_when_solved=0)
    expert.attach(env)
    actions, success = [], 0
    for _ in range(200):
        action, _ = expert.predict(obs)
        obs, _, _, _, info = env.step(action)
        actions.append(action)
        success += bool(info["success"])
        if success >= NEED:
            return np.asarray(actions, dtype=np.float32)
    return None


def band(task: str, actions: np.ndarray, z: float, step: float) -> tuple[float, float]:
    """The contiguous band of board heights around ``z`` where replaying ``actions``
    succeeds (grid ``step``); (z, z) when it fails even at z."""
    from dtail.experts.adroit_hammer import AdroitHammerExpert, HammerReference

    env = _env(task)
    ref = HammerReference(task=task, board_z=z, low=z, high=z, actions=actions)
    expert = AdroitHammerExpert(task, references=(ref,), params={"verify": 0})

    def works(h: float) -> bool:
        _set_board(env, h, 0)
        expert.attach(env)
        return expert.simulate(actions, stop_at=NEED) >= NEED

    if not works(z):
        return z, z
    low = high = z
    while low - step >= LOW - 1e-9 and works(low - step):
        low -= step
    while high + step <= HIGH + 1e-9 and works(high + step):
        high += step
    return round(low, 4), round(high, 4)


def search_reference(
    task: str,
    base: np.ndarray,
    z: float,
    *,
    seed: int,
    start: int = 80,
    knots: int = 7,
    spacing: int = 15,
    population: int = 24,
    elites: int = 6,
    iterations: int = 10,
    std: float = 0.3,
    mean: np.ndarray | None = None,
) -> tuple[np.ndarray | None, np.ndarray]:
    """A cross-entropy search for a sequence that succeeds at board height ``z``: ``base``
    (held after its end, to 200 steps) plus offsets of the arm and wrist targets (``A_ARRx
    A_ARRy A_WRJ1 A_WRJ0``), piecewise linear over ``knots`` knots ``spacing`` steps apart
    from step ``start`` (zero before it, the last knot's after). Score of a candidate: 10 ×
    steps with the nail at its goal + 100 × the nail's depth (``nail_dir``) − 10 × the
    closest head–nail distance. Stops at the first candidate with 30 success steps.

    Returns:
        (the successful actions or None, the final mean offsets ``(knots, 4)``).
    """
    import copy

    import mujoco

    from dtail.experts.adroit_hammer import GOAL_TOLERANCE

    env = _env(task)
    _set_board(env, z, 0)
    b = env.unwrapped
    m, d = b.model, b.data
    steps = 200
    full = np.concatenate([base] + [base[-1:]] * (steps - len(base)))[:steps].astype(np.float64)
    names = [m.actuator(i).name for i in range(m.nu)]
    cols = [names.index(n) for n in ("A_ARRx", "A_ARRy", "A_WRJ1", "A_WRJ0")]
    for t in range(start):  # the common prefix, once
        d.ctrl[:] = b.act_mean + np.clip(full[t], -1, 1) * b.act_rng
        mujoco.mj_step(m, d, nstep=b.frame_skip)
    nail_q = int(m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "nail_dir")])
    grid = start + spacing * np.arange(knots)

    def candidate(offsets: np.ndarray) -> np.ndarray:
        plan = full.copy()
        t = np.arange(start, steps)
        for j, c in enumerate(cols):
            plan[start:, c] += np.interp(t, grid, offsets[:, j])
        return np.clip(plan, -1.0, 1.0)

    def score(plan: np.ndarray) -> tuple[float, int]:
        sim = copy.copy(d)
        ctrl = b.act_mean + plan * b.act_rng
        success, closest = 0, np.inf
        for t in range(start, steps):
            sim.ctrl[:] = ctrl[t]
            mujoco.mj_step(m, sim, nstep=b.frame_skip)
            nail = sim.site_xpos[b.target_obj_site_id]
            closest = min(closest, float(np.linalg.norm(sim.site_xpos[b.tool_site_id] - nail)))
            if np.linalg.norm(nail - sim.site_xpos[b.goal_site_id]) < GOAL_TOLERANCE:
                success += 1
                if success >= NEED:
                    break
        return 10.0 * success + 100.0 * float(sim.qpos[nail_q]) - 10.0 * closest, success

    rng = np.random.default_rng(seed)
    mu = np.zeros((knots, len(cols))) if mean is None else mean.copy()
    sigma = np.full_like(mu, std)
    for _ in range(iterations):
        samples = mu + sigma * rng.standard_normal((population, *mu.shape))
        samples[0] = mu
        results = [score(candidate(x)) for x in samples]
        for x, (_, success) in zip(samples, results, strict=True):
            if success >= NEED:
                return candidate(x).astype(np.float32), x
        order = np.argsort([-r[0] for r in results])[:elites]
        mu = samples[order].mean(axis=0)
        sigma = samples[order].std(axis=0) + 0.02
    return None, mu


def main() -> None:
    import torch

    from dtail.experts.adroit_hammer import HammerReference, hammer_references
    from dtail.experts.adroit_hammer import save_hammer_references as save

    torch.set_num_threads(1)
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--task", default="hammer")
    parser.add_argument("--refs", default="", help="comma-separated z:seed")
    parser.add_argument("--step", type=float, default=0.0025)
    parser.add_argument("--search", default="", help="comma-separated board heights")
    parser.add_argument("--search-base", default=None, help="FILE:INDEX of the base reference")
    parser.add_argument("--merge", nargs="*", default=[])
    parser.add_argument("--bands", default=None, help="print the bands of a library")
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    if args.bands:
        for ref in hammer_references(path=args.bands):
            print(ref)
        return
    refs: list[HammerReference] = []
    for path in args.merge:
        refs.extend(hammer_references(path=path))
    for spec in filter(None, args.refs.split(",")):
        z, seed = float(spec.split(":")[0]), int(spec.split(":")[1])
        start = time.perf_counter()
        actions = mppi_reference(args.task, z, seed)
        took = time.perf_counter() - start
        if actions is None:
            print(f"{args.task} z={z:.4f} seed={seed}: MPPI failed ({took:.0f} s)", flush=True)
            continue
        low, high = band(args.task, actions, z, args.step)
        refs.append(HammerReference(task=args.task, board_z=z, low=low, high=high, actions=actions))
        print(f"{refs[-1]} (MPPI {took:.0f} s)", flush=True)
    for z in (float(x) for x in filter(None, args.search.split(","))):
        if not args.search_base:
            parser.error("--search needs --search-base FILE:INDEX")
        file, index = args.search_base.rsplit(":", 1)
        base = hammer_references(path=file)[int(index)].actions
        start = time.perf_counter()
        actions, _ = search_reference(args.task, base, z, seed=round(1000 * z))
        took = time.perf_counter() - start
        if actions is None:
            print(f"{args.task} z={z:.4f}: the search failed ({took:.0f} s)", flush=True)
            continue
        low, high = band(args.task, actions, z, args.step)
        refs.append(HammerReference(task=args.task, board_z=z, low=low, high=high, actions=actions))
        print(f"{refs[-1]} (search {took:.0f} s)", flush=True)
    if args.out and refs:
        save(refs, Path(args.out))
        print(f"wrote {len(refs)} references to {args.out}")


if __name__ == "__main__":
    main()
