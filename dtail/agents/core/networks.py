"""Network builders and the layer surgery that lets zero-padded networks grow when a task
of a larger state or action size joins, without changing what they compute on the old
tasks."""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import torch
from torch import nn

__all__ = ["build_mlp", "grow_linear_out", "remap_linear_inputs"]

_ACT: dict[str, type[nn.Module]] = {"tanh": nn.Tanh, "relu": nn.ReLU}


def build_mlp(
    n_in: int, hidden: Sequence[int], n_out: int, *, activation: str = "tanh"
) -> nn.Sequential:
    """Linear–activation stack `n_in → hidden… → n_out` (no activation on the output)."""
    if activation not in _ACT:
        raise ValueError(f"activation must be one of {sorted(_ACT)}, got {activation!r}")
    layers: list[nn.Module] = []
    sizes = [n_in, *hidden]
    for a, b in itertools.pairwise(sizes):
        layers += [nn.Linear(a, b), _ACT[activation]()]
    layers.append(nn.Linear(sizes[-1], n_out))
    return nn.Sequential(*layers)


def remap_linear_inputs(seq: nn.Sequential, n_in: int, positions: list[int]) -> None:
    """Re-lays the first Linear layer of `seq` on `n_in` inputs: old input column j moves to
    `positions[j]`, new columns get zero weights, so the network computes exactly the same
    function on the zero-padded inputs."""
    lin = seq[0]
    assert isinstance(lin, nn.Linear) and len(positions) == lin.in_features
    if n_in == lin.in_features and positions == list(range(n_in)):
        return
    # initialized on the CPU (the same numbers on every device), then moved where lin lives
    new = nn.Linear(n_in, lin.out_features, bias=lin.bias is not None).to(lin.weight.device)
    with torch.no_grad():
        new.weight.zero_()
        new.weight[:, positions] = lin.weight
        if lin.bias is not None:
            new.bias.copy_(lin.bias)
    seq[0] = new


def grow_linear_out(seq: nn.Sequential, n_out: int, *, init_scale: float = 0.01) -> None:
    """Adds outputs to the last Linear layer of `seq` (new rows small and random)."""
    lin = seq[-1]
    assert isinstance(lin, nn.Linear)
    if n_out == lin.out_features:
        return
    if n_out < lin.out_features:
        raise ValueError(f"cannot shrink a layer from {lin.out_features} to {n_out} outputs")
    new = nn.Linear(lin.in_features, n_out, bias=lin.bias is not None)
    with torch.no_grad():
        new.weight.normal_(0.0, init_scale)  # drawn on the CPU: the same on every device
        new = new.to(lin.weight.device)
        new.weight[: lin.out_features] = lin.weight
        if lin.bias is not None:
            new.bias.zero_()
            new.bias[: lin.out_features] = lin.bias
    seq[-1] = new
