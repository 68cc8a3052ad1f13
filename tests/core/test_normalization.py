"""dtail.data.RunningMeanStd equals NumPy's mean / var of everything seen."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dtail.data import RunningMeanStd


@settings(max_examples=40, deadline=None)
@given(
    sizes=st.lists(st.integers(1, 50), min_size=1, max_size=6),
    dim=st.integers(1, 7),
    seed=st.integers(0, 1000),
)
def test_update_and_merge_match_numpy(sizes: list[int], dim: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    batches = [rng.standard_normal((n, dim)) * 5 + 3 for n in sizes]
    rms = RunningMeanStd((dim,))
    for b in batches:
        rms.update(b)
    allx = np.concatenate(batches)
    np.testing.assert_allclose(rms.mean, allx.mean(0), atol=1e-5)
    np.testing.assert_allclose(rms.var, allx.var(0), atol=1e-5)
    assert rms.count == len(allx)
    left, right = RunningMeanStd((dim,)), RunningMeanStd((dim,))
    for i, b in enumerate(batches):
        (left if i % 2 else right).update(b)
    left.merge(right)
    np.testing.assert_allclose(left.mean, allx.mean(0), atol=1e-5)
    np.testing.assert_allclose(left.var, allx.var(0), atol=1e-5)


def test_normalize_clip_shapes_and_state() -> None:
    rms = RunningMeanStd((2, 3))
    x = np.random.default_rng(0).standard_normal((100, 2, 3)) * 4 + 1
    rms.update(x)
    z = rms.normalize(x)
    assert z.dtype == np.float32 and z.shape == x.shape
    np.testing.assert_allclose(z.reshape(100, -1).mean(0), 0, atol=1e-5)
    np.testing.assert_allclose(z.reshape(100, -1).std(0), 1, atol=1e-4)
    assert np.abs(rms.normalize(x * 100, clip=5.0)).max() <= 5.0
    single = rms.normalize(x[0])
    assert single.shape == (2, 3)
    other = RunningMeanStd((2, 3))
    other.load_state_dict(rms.state_dict())
    np.testing.assert_array_equal(other.mean, rms.mean)
    assert other.count == rms.count
    # pickled (what an env worker receives): the same statistics, bit for bit
    copy = pickle.loads(pickle.dumps(rms))
    assert copy.shape == rms.shape and copy.count == rms.count
    np.testing.assert_array_equal(copy.var, rms.var)
    np.testing.assert_array_equal(copy.normalize(x), z)


def test_bad_input() -> None:
    rms = RunningMeanStd(3)
    with pytest.raises(ValueError, match="batch"):
        rms.update(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="NaN"):
        rms.update(np.array([[1.0, np.nan, 0.0]]))
    with pytest.raises(ValueError, match="merge"):
        rms.merge(RunningMeanStd(4))
    with pytest.raises(ValueError, match="shape"):
        RunningMeanStd((0,))
    with pytest.raises(ValueError, match="shape"):
        RunningMeanStd(2).load_state_dict(rms.state_dict())
    assert rms.count == 0
