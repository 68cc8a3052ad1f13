"""dtail.rl.gae against SB3's RolloutBuffer.compute_returns_and_advantage (T = 2048, 8 envs)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch
from _timing import compare, report

T, ENVS = 2048, 8


def run(repeats: int = 5) -> list[dict[str, object]]:
    from stable_baselines3.common.buffers import RolloutBuffer

    import dtail

    rng = np.random.default_rng(0)
    rewards = rng.standard_normal((T, ENVS), dtype=np.float32)
    values = rng.standard_normal((T, ENVS), dtype=np.float32)
    starts = (rng.random((T, ENVS)) < 0.01).astype(np.float32)
    last_values = rng.standard_normal(ENVS, dtype=np.float32)
    last_dones = (rng.random(ENVS) < 0.5).astype(np.float32)

    rb = RolloutBuffer(
        T,
        gym.spaces.Box(-1, 1, (3,)),
        gym.spaces.Box(-1, 1, (1,)),
        device="cpu",
        gamma=0.99,
        gae_lambda=0.95,
        n_envs=ENVS,
    )
    rb.rewards[:] = rewards
    rb.values[:] = values
    rb.episode_starts[:] = starts
    lv = torch.as_tensor(last_values)

    times = compare(
        {
            "dtail.rl.gae": lambda: dtail.rl.gae(
                rewards, values, starts, last_values, last_dones, gamma=0.99, gae_lambda=0.95
            ),
            "sb3 compute_returns_and_advantage": lambda: rb.compute_returns_and_advantage(
                lv, last_dones
            ),
        },
        repeats=repeats,
    )
    return report(
        "GAE, T = 2048, 8 envs", times, "dtail.rl.gae", {"sb3 compute_returns_and_advantage": 100}
    )


if __name__ == "__main__":
    run()
