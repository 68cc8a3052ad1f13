"""cartpole-continuous reproduces gymnasium CartPole-v1 exactly for actions ±1."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import dtail.envs as envs


def test_parity_with_cartpole_v1() -> None:
    reference = gym.make("CartPole-v1")
    ours = envs.make_env("cartpole-continuous")
    rng = np.random.default_rng(0)
    steps = episodes = 0
    obs_ref, _ = reference.reset(seed=11)
    obs, _ = ours.reset(seed=11)
    np.testing.assert_array_equal(obs, obs_ref)
    while steps < 600 or episodes < 5:
        push = int(rng.integers(2))
        obs_ref, rew_ref, term_ref, trunc_ref, _ = reference.step(push)
        obs, rew, term, trunc, _ = ours.step(np.array([1.0 if push else -1.0], dtype=np.float32))
        np.testing.assert_array_equal(obs, obs_ref)
        assert obs.dtype == obs_ref.dtype
        assert (rew, term, trunc) == (rew_ref, term_ref, trunc_ref)
        steps += 1
        if term or trunc:
            episodes += 1
            # later episodes continue the seeded random stream on both sides
            seed = 100 + episodes if episodes % 2 else None
            obs_ref, _ = reference.reset(seed=seed)
            obs, _ = ours.reset(seed=seed)
            np.testing.assert_array_equal(obs, obs_ref)
    assert episodes >= 5


def test_force_is_ten_times_the_clipped_action() -> None:
    from gymnasium.envs.classic_control.cartpole import CartPoleEnv

    ours = envs.make_env("cartpole-continuous")
    reference = CartPoleEnv()
    for action, force in [(0.5, 5.0), (-0.25, -2.5), (3.0, 10.0), (-7.0, -10.0)]:
        ours.reset(seed=5)
        reference.reset(seed=5)
        reference.force_mag = abs(force)
        obs, *_ = ours.step(np.array([action], dtype=np.float32))
        obs_ref, *_ = reference.step(int(force > 0))
        np.testing.assert_array_equal(obs, obs_ref)
    ours.reset(seed=5)
    obs, *_ = ours.step(np.array([0.0], dtype=np.float32))
    assert obs[1] == pytest.approx(ours.unwrapped.state[1])  # no push: only gravity acts


def test_action_validation() -> None:
    env = envs.make_env("cartpole-continuous", seed=0)
    env.reset()
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
    with pytest.raises(ValueError, match="one finite float"):
        env.step(np.array([np.nan], dtype=np.float32))
    with pytest.raises(ValueError, match="one finite float"):
        env.step(np.zeros(2, dtype=np.float32))
    env.step(np.array([0.3], dtype=np.float32))  # still usable
    assert env.unwrapped.force_mag == 10.0
