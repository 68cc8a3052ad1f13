"""dtail.rl.gae equals stable-baselines3's RolloutBuffer.compute_returns_and_advantage."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from stable_baselines3.common.buffers import RolloutBuffer

from dtail.rl import gae


def sb3_reference(rewards, values, starts, last_values, last_dones, gamma, lam):
    T, n = rewards.shape
    rb = RolloutBuffer(
        T,
        gym.spaces.Box(-1, 1, (1,)),
        gym.spaces.Box(-1, 1, (1,)),
        device="cpu",
        gamma=gamma,
        gae_lambda=lam,
        n_envs=n,
    )
    rb.rewards[:] = rewards
    rb.values[:] = values
    rb.episode_starts[:] = starts
    rb.compute_returns_and_advantage(torch.as_tensor(last_values), last_dones)
    return rb.advantages, rb.returns


@settings(max_examples=40, deadline=None)
@given(
    T=st.integers(1, 64),
    n=st.integers(1, 9),
    gamma=st.floats(0, 1),
    lam=st.floats(0, 1),
    seed=st.integers(0, 2**31),
)
def test_matches_sb3(T: int, n: int, gamma: float, lam: float, seed: int) -> None:
    rng = np.random.default_rng(seed)
    rewards = rng.standard_normal((T, n)).astype(np.float32) * 3
    values = rng.standard_normal((T, n)).astype(np.float32) * 3
    starts = (rng.random((T, n)) < 0.2).astype(np.float32)
    last_values = rng.standard_normal(n).astype(np.float32)
    last_dones = (rng.random(n) < 0.5).astype(np.float32)
    adv, ret = gae(rewards, values, starts, last_values, last_dones, gamma=gamma, gae_lambda=lam)
    ref_adv, ref_ret = sb3_reference(rewards, values, starts, last_values, last_dones, gamma, lam)
    np.testing.assert_allclose(adv, ref_adv, atol=1e-5, rtol=1e-5)
    np.testing.assert_allclose(ret, ref_ret, atol=1e-5, rtol=1e-5)
    assert adv.dtype == np.float32 and adv.shape == (T, n)


def test_accepts_lists_and_bools() -> None:
    _adv, ret = gae(
        [[1.0], [1.0]], [[0.0], [0.0]], [[1], [0]], [0.0], [True], gamma=1.0, gae_lambda=1.0
    )
    np.testing.assert_allclose(ret[:, 0], [2.0, 1.0])


@pytest.mark.parametrize(
    "name,kw",
    [
        ("gamma", {"gamma": 1.5, "gae_lambda": 0.9}),
        ("gae_lambda", {"gamma": 0.9, "gae_lambda": -0.1}),
        ("gamma", {"gamma": float("nan"), "gae_lambda": 0.9}),
    ],
)
def test_rejects_parameters_outside_unit_interval(name: str, kw: dict) -> None:
    z = np.zeros((3, 2), np.float32)
    with pytest.raises(ValueError, match=name):
        gae(z, z, z, z[0], z[0], **kw)


def test_rejects_mismatched_shapes() -> None:
    z = np.zeros((3, 2), np.float32)
    with pytest.raises(ValueError, match="values"):
        gae(z, np.zeros((2, 3), np.float32), z, z[0], z[0], gamma=0.9, gae_lambda=0.9)
    with pytest.raises(ValueError, match="last_values"):
        gae(z, z, z, np.zeros(3), z[0], gamma=0.9, gae_lambda=0.9)
    with pytest.raises(ValueError, match="rewards"):
        gae(np.zeros(3), z, z, z[0], z[0], gamma=0.9, gae_lambda=0.9)
