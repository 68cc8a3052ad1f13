"""dtail.features: build_inputs against a NumPy reference; mlp_forward against torch, on
the module's own memory."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from torch import nn

from dtail.data import RunningMeanStd
from dtail.features import FeatureLayout, TaskSpec, build_inputs, compile_mlp, mlp_forward


def reference_inputs(obs, act, tasks, layout, rms=None, eps=1e-8):
    n = len(obs)
    out = np.zeros((n, layout.width), np.float32)
    for i in range(n):
        spec = layout.tasks[tasks[i]]
        s = np.asarray(obs[i][: spec.obs_dim], np.float64)
        if rms is not None:
            s = (s - rms.mean[: spec.obs_dim]) / np.sqrt(rms.var[: spec.obs_dim] + eps)
        out[i, : spec.obs_dim] = s
        if layout.include_action:
            a = out[i, layout.max_obs_dim :]
            if spec.discrete:
                a[int(act[i][0])] = 1.0
            else:
                a[: spec.act_dim] = act[i][: spec.act_dim]
    return out


LAYOUT = FeatureLayout([TaskSpec(3, 1), TaskSpec(4, 2, discrete=True), TaskSpec(2, 3)])


@settings(max_examples=40, deadline=None)
@given(n=st.integers(1, 40), seed=st.integers(0, 1000), normalize=st.booleans())
def test_mixed_tasks_match_reference(n: int, seed: int, normalize: bool) -> None:
    rng = np.random.default_rng(seed)
    tasks = rng.integers(0, 3, n)
    obs = rng.standard_normal((n, 4)).astype(np.float32)
    act = rng.standard_normal((n, 3)).astype(np.float32)
    act[tasks == 1, 0] = rng.integers(0, 2, (tasks == 1).sum())
    rms = None
    if normalize:
        rms = RunningMeanStd((4,))
        rms.update(rng.standard_normal((50, 4)) * 2 + 1)
    out = build_inputs(obs, act, task=tasks, layout=LAYOUT, obs_rms=rms)
    np.testing.assert_allclose(out, reference_inputs(obs, act, tasks, LAYOUT, rms), atol=1e-5)


def test_single_task_discrete_indices_and_preallocated_out() -> None:
    layout = FeatureLayout([TaskSpec(3, 1), TaskSpec(4, 2, discrete=True)])
    obs = np.arange(8, dtype=np.float32).reshape(2, 4)
    out = np.full((2, layout.width), 9.0, np.float32)
    got = build_inputs(obs, np.array([1, 0]), task=1, layout=layout, out=out)
    assert got is out
    np.testing.assert_array_equal(out, [[0, 1, 2, 3, 0, 1], [4, 5, 6, 7, 1, 0]])
    pend = build_inputs(np.ones((1, 3)), [[0.5]], task=0, layout=layout)
    np.testing.assert_array_equal(pend, [[1, 1, 1, 0, 0.5, 0]])
    state_only = FeatureLayout([TaskSpec(3, 1), TaskSpec(4, 2)], include_action=False)
    assert build_inputs(np.ones((2, 3)), task=0, layout=state_only).shape == (2, 4)


def test_from_spaces() -> None:
    import gymnasium as gym

    spec = TaskSpec.from_spaces(gym.spaces.Box(-1, 1, (4,)), gym.spaces.Discrete(2))
    assert spec == TaskSpec(4, 2, True)
    with pytest.raises(TypeError):
        TaskSpec.from_spaces(gym.spaces.Discrete(3), gym.spaces.Discrete(2))


def test_layout_pickles() -> None:
    layout = FeatureLayout([TaskSpec(3, 1, False), TaskSpec(5, 2, False)], include_action=False)
    copy = pickle.loads(pickle.dumps(layout))
    assert copy.tasks == layout.tasks and not copy.include_action
    obs = np.random.default_rng(0).standard_normal((4, 5)).astype(np.float32)
    np.testing.assert_array_equal(
        build_inputs(obs, task=1, layout=copy), build_inputs(obs, task=1, layout=layout)
    )


def test_build_inputs_errors() -> None:
    with pytest.raises(ValueError, match="action index"):
        build_inputs(np.zeros((1, 4)), [[2]], task=1, layout=LAYOUT)
    with pytest.raises(ValueError, match="unknown task id 7"):
        build_inputs(np.zeros((1, 4)), [[0]], task=7, layout=LAYOUT)
    with pytest.raises(ValueError, match="state dimensions"):
        build_inputs(np.zeros((1, 2)), [[0]], task=1, layout=LAYOUT)
    with pytest.raises(ValueError, match="act is required"):
        build_inputs(np.zeros((1, 4)), task=0, layout=LAYOUT)
    with pytest.raises(ValueError, match="obs_rms"):
        build_inputs(np.zeros((1, 4)), [[0]], task=0, layout=LAYOUT, obs_rms=RunningMeanStd(2))
    with pytest.raises(ValueError, match="task"):
        build_inputs(np.zeros((2, 4)), np.zeros((2, 3)), task=[0, 1, 2], layout=LAYOUT)
    with pytest.raises(TypeError, match="out"):
        build_inputs(np.zeros((1, 4)), [[0]], task=0, layout=LAYOUT, out=np.zeros((1, 7)))
    with pytest.raises(ValueError, match="obs_dim"):
        TaskSpec(0, 1)


def make_mlp(sizes: list[int], act: type[nn.Module], seed: int) -> nn.Sequential:
    torch.manual_seed(seed)
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1], bias=(i % 2 == 0)))
        if i < len(sizes) - 2:
            layers.append(act())
    return nn.Sequential(*layers)


@settings(max_examples=40, deadline=None)
@given(
    sizes=st.lists(st.integers(1, 70), min_size=2, max_size=4),
    batch=st.integers(1, 37),
    act=st.sampled_from([nn.Tanh, nn.ReLU, nn.Identity]),
    seed=st.integers(0, 1000),
)
def test_mlp_forward_matches_torch(
    sizes: list[int], batch: int, act: type[nn.Module], seed: int
) -> None:
    m = make_mlp(sizes, act, seed)
    x = torch.randn(batch, sizes[0]) * 2
    with torch.no_grad():
        ref = m(x)
    out = mlp_forward(x, m, backend="rust")
    assert isinstance(out, torch.Tensor)
    torch.testing.assert_close(out, ref, atol=1e-5, rtol=1e-5)
    np.testing.assert_allclose(
        mlp_forward(x.numpy(), m, backend="rust"), ref.numpy(), atol=1e-5, rtol=1e-5
    )


@pytest.mark.parametrize("batch", [16, 1023, 2500])
def test_mlp_forward_large_batches_match_torch(batch: int) -> None:
    # the row-tiled kernel, with and without a partial last tile
    m = make_mlp([39, 64, 64, 4], nn.Tanh, 3)
    x = torch.randn(batch, 39) * 2
    with torch.no_grad():
        ref = m(x)
    torch.testing.assert_close(mlp_forward(x, m, backend="rust"), ref, atol=1e-5, rtol=1e-5)


def test_mlp_sees_optimizer_steps_without_copying() -> None:
    m = make_mlp([5, 8, 2], nn.Tanh, 0)
    x = torch.randn(4, 5)
    compiled = compile_mlp(m)
    for arr, p in zip(compiled.arrays, [m[0].weight, m[2].weight, m[0].bias], strict=True):
        assert np.shares_memory(arr, p.detach().numpy())
    opt = torch.optim.SGD(m.parameters(), lr=0.5)
    before = mlp_forward(x, m).clone()
    loss = m(x).pow(2).sum()
    loss.backward()
    opt.step()
    after = mlp_forward(x, m)
    assert not torch.allclose(before, after)
    with torch.no_grad():
        torch.testing.assert_close(after, m(x), atol=1e-5, rtol=1e-5)
    assert compile_mlp(m) is compiled  # same plan: no recompilation, no copy


def test_mlp_replaced_parameters_recompile() -> None:
    m = make_mlp([3, 4, 1], nn.ReLU, 0)
    x = torch.randn(2, 3)
    mlp_forward(x, m)
    with torch.no_grad():
        m[0].weight = nn.Parameter(torch.randn(4, 3))
    with torch.no_grad():
        torch.testing.assert_close(mlp_forward(x, m), m(x), atol=1e-5, rtol=1e-5)


def test_mlp_dispatch_and_fallbacks() -> None:
    m = make_mlp([6, 8, 2], nn.Tanh, 0)
    big = torch.randn(5000, 6)
    with torch.no_grad():
        torch.testing.assert_close(mlp_forward(big, m), m(big), atol=1e-5, rtol=1e-5)
    m64 = make_mlp([6, 8, 2], nn.Tanh, 0).double()
    x64 = torch.randn(3, 6, dtype=torch.float64)
    with torch.no_grad():
        torch.testing.assert_close(mlp_forward(x64, m64), m64(x64))
    with pytest.raises(TypeError, match="float32"):
        mlp_forward(x64, m64, backend="rust")
    odd = nn.Sequential(nn.Linear(3, 3), nn.Sigmoid())
    with pytest.raises(TypeError, match="Sigmoid"):
        mlp_forward(torch.randn(2, 3), odd, backend="rust")
    xo = torch.randn(2, 3)
    with torch.no_grad():
        torch.testing.assert_close(mlp_forward(xo, odd), odd(xo))  # auto falls back to torch
    with pytest.raises(ValueError, match="backend"):
        mlp_forward(torch.randn(2, 6), m, backend="jax")
    with pytest.raises(ValueError, match="x must have shape"):
        mlp_forward(torch.randn(2, 5), m, backend="rust")
