"""A hand-written Acrobot expert (energy pumping) for DAIL-GAN tests: Acrobot as a
Discrete expert domain without RL training inside unit tests."""

from __future__ import annotations

import numpy as np

from dtail.data import Demonstrations, Domain, Trajectory
from dtail.envs import make_env


def acrobot_controller(obs: np.ndarray) -> np.int64:
    """Torque +1 / −1 in the direction of the second joint's velocity (pumps energy;
    reaches the line in 65–125 steps on the seeds tried)."""
    return np.int64(2 if obs[5] > 0 else 0)


def collect_acrobot(n: int, seed: int) -> Demonstrations:
    """`n` Acrobot demonstrations by `acrobot_controller` (the ones that reach the line)."""
    env = make_env("acrobot")
    trajs = []
    i = 0
    while len(trajs) < n:
        if i >= 10 * n:
            raise RuntimeError(f"the Acrobot controller succeeded {len(trajs)} times in {i}")
        obs, _ = env.reset(seed=seed + i)
        i += 1
        os, acts, rews = [obs], [], []
        while True:
            a = acrobot_controller(obs)
            obs, r, term, trunc, info = env.step(a)
            os.append(obs)
            acts.append(a)
            rews.append(r)
            if term or trunc:
                break
        if not info.get("is_success", False):
            continue
        infos = (*({} for _ in acts[:-1]), {"is_success": True})
        trajs.append(
            Trajectory(
                obs=np.array(os, np.float32),
                acts=np.array(acts, np.int64),
                rews=np.array(rews, np.float32),
                infos=infos,
                terminal=bool(term),
                task="acrobot",
                domain=Domain("acrobot"),
                success=True,
            )
        )
    env.close()
    return Demonstrations(trajs, expert="controller", seed=seed)
