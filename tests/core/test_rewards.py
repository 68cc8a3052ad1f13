"""dtail.rewards.from_logits: softplus / identity, stable for huge logits."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from dtail import rewards


@settings(max_examples=50, deadline=None)
@given(arrays(np.float32, st.integers(1, 300), elements=st.floats(-1e4, 1e4, width=32)))
def test_gail_reward_is_softplus(x: np.ndarray) -> None:
    r = rewards.from_logits(x)
    assert r.dtype == np.float32 and r.shape == x.shape
    assert np.all(np.isfinite(r)) and np.all(r >= 0)
    np.testing.assert_allclose(r, np.logaddexp(0.0, x.astype(np.float64)), atol=1e-5, rtol=1e-6)


def test_gail_is_minus_log_one_minus_d() -> None:
    logits = np.array([-3.0, 0.0, 2.0], np.float32)
    d = 1 / (1 + np.exp(-logits.astype(np.float64)))
    np.testing.assert_allclose(rewards.from_logits(logits), -np.log(1 - d), rtol=1e-6)


def test_extremes() -> None:
    r = rewards.from_logits([1e4, -1e4, 1e30, -1e30])
    assert r[0] == pytest.approx(1e4) and r[1] < 1e-30 and np.all(np.isfinite(r))


def test_airl_is_identity_and_torch_in_torch_out() -> None:
    x = np.array([[1.5, -2.0]], np.float32)
    np.testing.assert_array_equal(rewards.from_logits(x, "airl"), x)
    t = torch.tensor([0.0, 1.0])
    out = rewards.from_logits(t)
    assert isinstance(out, torch.Tensor)
    torch.testing.assert_close(out, torch.nn.functional.softplus(t))
    t64 = torch.tensor([0.0, 50.0], dtype=torch.float64)
    torch.testing.assert_close(
        rewards.from_logits(t64), torch.tensor([np.log(2.0), 50.0], dtype=torch.float64)
    )


def test_bad_kind() -> None:
    with pytest.raises(ValueError, match="kind"):
        rewards.from_logits([0.0], "wgan")  # type: ignore[arg-type]
