"""ReplayBuffer.sample(256) on 100k rows of (obs 39, act 4, next_obs 39) against NumPy fancy
indexing, cpprb and SB3; ReplayBuffer.add of one transition against SB3's add."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
from _timing import compare, report

N, OBS, ACT, BATCH = 100_000, 39, 4, 256


def run(repeats: int = 5) -> list[dict[str, object]]:
    import cpprb
    from stable_baselines3.common.buffers import ReplayBuffer as SB3Buffer

    import dtail

    rng = np.random.default_rng(0)
    obs = rng.standard_normal((N, OBS), dtype=np.float32)
    act = rng.standard_normal((N, ACT), dtype=np.float32)
    rew = rng.standard_normal(N, dtype=np.float32)
    nxt = rng.standard_normal((N, OBS), dtype=np.float32)
    done = (rng.random(N) < 0.01).astype(np.float32)

    ours = dtail.ReplayBuffer(N, OBS, ACT, seed=0)
    ours.add(obs, act, rew, nxt, done, episode=np.arange(N) // 500, t=np.arange(N) % 500, task=0)

    cp = cpprb.ReplayBuffer(
        N,
        env_dict={
            "obs": {"shape": OBS},
            "act": {"shape": ACT},
            "rew": {},
            "next_obs": {"shape": OBS},
            "done": {},
        },
    )
    cp.add(obs=obs, act=act, rew=rew, next_obs=nxt, done=done)

    box_o = gym.spaces.Box(-np.inf, np.inf, (OBS,), np.float32)
    box_a = gym.spaces.Box(-1, 1, (ACT,), np.float32)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sb3 = SB3Buffer(N, box_o, box_a, device="cpu", n_envs=1)
    sb3.observations[:, 0] = obs
    sb3.actions[:, 0] = act
    sb3.rewards[:, 0] = rew
    sb3.next_observations[:, 0] = nxt
    sb3.dones[:, 0] = done
    sb3.full = True

    def numpy_fancy() -> object:
        idx = rng.integers(0, N, BATCH)
        return obs[idx], act[idx], rew[idx], nxt[idx], done[idx]

    times = compare(
        {
            "dtail ReplayBuffer.sample": lambda: ours.sample(BATCH),
            "numpy fancy indexing": numpy_fancy,
            "cpprb ReplayBuffer.sample": lambda: cp.sample(BATCH),
            "sb3 ReplayBuffer.sample": lambda: sb3.sample(BATCH),
        },
        repeats=repeats,
    )
    rows = report(
        "sample(256) of 100k rows",
        times,
        "dtail ReplayBuffer.sample",
        {"numpy fancy indexing": 3, "cpprb ReplayBuffer.sample": 3, "sb3 ReplayBuffer.sample": 6},
    )

    small = dtail.ReplayBuffer(N, OBS, ACT, seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sb3_small = SB3Buffer(N, box_o, box_a, device="cpu", n_envs=1)
    o1, a1, n1 = obs[:1], act[:1], nxt[:1]
    r1, d1 = np.zeros(1, np.float32), np.zeros(1, np.float32)
    infos = [{}]

    times = compare(
        {
            "dtail ReplayBuffer.add": lambda: small.add(o1, a1, r1, n1, d1, episode=0, t=0, task=0),
            "sb3 ReplayBuffer.add": lambda: sb3_small.add(o1, n1, a1, r1, d1, infos),
        },
        repeats=repeats,
    )
    rows += report(
        "add of one transition", times, "dtail ReplayBuffer.add", {"sb3 ReplayBuffer.add": 1}
    )
    return rows


if __name__ == "__main__":
    run()
