"""Feature extraction on the hot path.

- `build_inputs` builds a batch's network inputs in one pass into one float32 array:
  per-task zero-padding of states and actions to the shared sizes, one-hot encoding of
  discrete actions, optional normalization, state ⊕ action.
- `mlp_forward` is an inference-only forward pass of a small torch MLP computed in Rust on
  the module's own CPU float32 parameter memory (no copy; it sees every optimizer step). A
  size-based dispatch sends large batches to torch, which is faster there.
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from numpy.typing import NDArray
from torch import nn

from dtail import _rust
from dtail._arrays import as_f32, as_i64
from dtail.data.normalization import RunningMeanStd

__all__ = [
    "RUST_MLP_MAX_WORK",
    "FeatureLayout",
    "TaskSpec",
    "build_inputs",
    "compile_mlp",
    "mlp_forward",
]


@dataclass(frozen=True)
class TaskSpec:
    """Sizes of one task's inputs.

    Attributes:
        obs_dim: state dimensions.
        act_dim: action dimensions (continuous) or number of actions (discrete).
        discrete: actions are indices, one-hot encoded at the network input.
    """

    obs_dim: int
    act_dim: int
    discrete: bool = False

    def __post_init__(self) -> None:
        for name in ("obs_dim", "act_dim"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v <= 0:
                raise ValueError(f"{name} must be a positive int, got {v!r}")

    @classmethod
    def from_spaces(
        cls, observation_space: gym.Space[Any], action_space: gym.Space[Any]
    ) -> TaskSpec:
        """The spec of a Gymnasium env with a flat Box observation space."""
        if not isinstance(observation_space, gym.spaces.Box) or len(observation_space.shape) != 1:
            raise TypeError(f"observation_space must be a 1-D Box, got {observation_space}")
        if isinstance(action_space, gym.spaces.Discrete):
            return cls(int(observation_space.shape[0]), int(action_space.n), True)
        if isinstance(action_space, gym.spaces.Box) and len(action_space.shape) == 1:
            return cls(int(observation_space.shape[0]), int(action_space.shape[0]), False)
        raise TypeError(f"action_space must be Discrete or a 1-D Box, got {action_space}")


class FeatureLayout:
    """The shared input layout of a set of tasks: states padded to the largest state size,
    actions to the largest action width (one-hot width for discrete tasks)."""

    def __init__(self, tasks: Sequence[TaskSpec], *, include_action: bool = True) -> None:
        specs = list(tasks)
        if not specs:
            raise ValueError("tasks must hold at least one TaskSpec")
        for i, s in enumerate(specs):
            if not isinstance(s, TaskSpec):
                raise TypeError(f"tasks[{i}] must be a TaskSpec, got {type(s).__name__}")
        self.tasks: tuple[TaskSpec, ...] = tuple(specs)
        self._core = _rust.FeatureLayout(
            [(s.obs_dim, s.act_dim, s.discrete) for s in specs], include_action
        )

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickled as the specs it was built from (an env worker rebuilds it)."""
        return (_layout, (self.tasks, self.include_action))

    @property
    def width(self) -> int:
        """Width of one built input row."""
        return self._core.width

    @property
    def max_obs_dim(self) -> int:
        """Padded state size."""
        return self._core.max_obs_dim

    @property
    def max_act_dim(self) -> int:
        """Padded action width."""
        return self._core.max_act_dim

    @property
    def include_action(self) -> bool:
        """Whether rows are state ⊕ action (else state only)."""
        return self._core.include_action

    def __repr__(self) -> str:
        return f"FeatureLayout(tasks={list(self.tasks)}, include_action={self.include_action})"


def _layout(tasks: Sequence[TaskSpec], include_action: bool) -> FeatureLayout:
    """`FeatureLayout.__reduce__`'s rebuild."""
    return FeatureLayout(tasks, include_action=include_action)


def build_inputs(
    obs: Any,
    act: Any = None,
    *,
    task: int | Any,
    layout: FeatureLayout,
    obs_rms: RunningMeanStd | None = None,
    epsilon: float = 1e-8,
    clip: float | None = None,
    out: NDArray[np.float32] | None = None,
) -> NDArray[np.float32]:
    """Builds `(n, layout.width)` float32 network inputs in one pass.

    Args:
        obs: (n, d) states; d ≥ each row's task state size (extra columns are ignored, so
            already-padded states work).
        act: (n, d_a) actions, or (n,) action indices for discrete tasks; required when the
            layout includes actions.
        task: one task index for the whole batch, or an (n,) array of per-row task indices.
        layout: the tasks' shared layout.
        obs_rms: optional statistics of shape (layout.max_obs_dim,); each row's own state
            dimensions are normalized, padding stays exactly zero.
        epsilon: added to the variance before the square root.
        clip: clip normalized states to ±clip.
        out: a preallocated (n, layout.width) C-contiguous float32 array to fill.
    """
    if not isinstance(layout, FeatureLayout):
        raise TypeError(f"layout must be a FeatureLayout, got {type(layout).__name__}")
    o = as_f32(obs, "obs")
    if o.ndim == 1:
        o = o.reshape(1, -1)
    if o.ndim != 2:
        raise ValueError(f"obs must have shape (n, obs_dim), got {o.shape}")
    n = o.shape[0]
    a = None
    if act is not None:
        a = as_f32(act, "act")
        if a.ndim == 1:
            a = a.reshape(n, -1) if a.shape[0] == n else a.reshape(1, -1)
        if a.ndim != 2 or a.shape[0] != n:
            raise ValueError(f"act must have {n} rows like obs, got shape {a.shape}")
    elif layout.include_action:
        raise ValueError("act is required: the layout includes actions")
    task_ids = None
    task_scalar = 0
    if isinstance(task, int | np.integer) and not isinstance(task, bool):
        task_scalar = int(task)
    else:
        task_ids = as_i64(task, "task").reshape(-1)
        if task_ids.shape != (n,):
            raise ValueError(f"task must be an int or have shape ({n},), got {task_ids.shape}")
    core_rms = None
    if obs_rms is not None:
        if obs_rms.shape != (layout.max_obs_dim,):
            raise ValueError(
                f"obs_rms must have shape ({layout.max_obs_dim},), the "
                f"padded state size, got {obs_rms.shape}"
            )
        core_rms = obs_rms._core
    if out is None:
        out = np.empty((n, layout.width), dtype=np.float32)
    elif not (isinstance(out, np.ndarray) and out.dtype == np.float32 and out.flags.c_contiguous):
        raise TypeError("out must be a C-contiguous float32 array")
    _rust.build_inputs(
        layout._core, o, a, task_scalar, task_ids, core_rms, float(epsilon), clip, out
    )
    return out


# --- MLP forward ----------------------------------------------------------------------

RUST_MLP_MAX_WORK = 4_000_000 if _rust.mlp_kernel() == "avx2+fma" else 1_200_000
"""Batch rows × multiply-adds per row up to which `mlp_forward` runs in Rust; larger batches
go to torch, whose BLAS uses every core. On the 2-core benchmark machine the single-threaded
AVX2 + FMA kernel beat torch up to 512 rows of a 39-64-64-4 network (3.5M multiply-adds) and
lost at 1024–2048; the portable kernel loses beyond about 1.2M. Measured by
`python benchmarks/bench_mlp.py --sweep`."""

_ACTIVATIONS: dict[type[nn.Module], str] = {
    nn.Tanh: "tanh",
    nn.ReLU: "relu",
    nn.Identity: "identity",
}


class _CompiledMLP:
    """A Rust inference plan over a module's parameters, plus what detects that it went stale.

    `plan` is None when the module cannot run in Rust (unsupported layers, non-CPU or
    non-float32 parameters); `reason` says why.
    """

    def __init__(self, module: nn.Module) -> None:
        # Every (owner's parameter dict, name, tensor, data pointer): a replaced parameter or
        # storage (`module.to(...)`, `layer.weight = ...`) makes the plan stale.
        self.slots = [
            (m._parameters, name, p, p.data_ptr())
            for m in module.modules()
            for name, p in m._parameters.items()
            if p is not None
        ]
        self.params: list[torch.Tensor] = [s[2] for s in self.slots]
        # the layer objects themselves: replacing a layer (module[0] = ...) makes it stale too
        self.module_dict = module._modules
        self.children = list(module._modules.items())
        self.plan: _rust.MlpPlan | None = None
        self.arrays: list[np.ndarray] = []
        self.flops_per_row = 0
        self.reason = ""
        try:
            self._build(module)
        except TypeError as e:
            self.reason = str(e)

    def _build(self, module: nn.Module) -> None:
        if not isinstance(module, nn.Sequential):
            raise TypeError(
                "module must be an nn.Sequential of Linear and "
                f"activation layers, got {type(module).__name__}"
            )
        for p in self.params:
            if p.device.type != "cpu" or p.dtype != torch.float32 or not p.is_contiguous():
                raise TypeError(
                    "parameters must be contiguous CPU float32 "
                    f"tensors, got {p.dtype} on {p.device}"
                )
        layers: list[nn.Linear] = []
        acts: list[str] = []
        for i, child in enumerate(module):
            if isinstance(child, nn.Linear):
                layers.append(child)
                acts.append("identity")
            elif type(child) in _ACTIVATIONS:
                if not layers:
                    raise TypeError(
                        f"layer {i} ({type(child).__name__}) comes before any Linear layer"
                    )
                if _ACTIVATIONS[type(child)] != "identity":
                    if acts[-1] != "identity":
                        raise TypeError(f"layer {i}: two activations after one Linear layer")
                    acts[-1] = _ACTIVATIONS[type(child)]
            else:
                raise TypeError(
                    f"layer {i} is {type(child).__name__}; mlp_forward "
                    "supports Linear, Tanh, ReLU and Identity"
                )
        if not layers:
            raise TypeError("the module has no Linear layer")
        weights: list[np.ndarray] = []
        biases: list[np.ndarray | None] = []
        for lin in layers:
            # .detach().numpy() shares the parameter's memory: no copy, and in-place
            # optimizer updates are seen by the next forward.
            weights.append(lin.weight.detach().numpy())
            biases.append(None if lin.bias is None else lin.bias.detach().numpy())
        self.arrays = weights + [b for b in biases if b is not None]
        self.plan = _rust.MlpPlan(weights, biases, acts)
        self.flops_per_row = self.plan.flops_per_row

    def fresh(self) -> bool:
        """False once a layer, a parameter or a parameter's storage was replaced."""
        if len(self.module_dict) != len(self.children):
            return False
        for name, child in self.children:
            if self.module_dict.get(name) is not child:
                return False
        for params, name, p, ptr in self.slots:
            if params.get(name) is not p or p.data_ptr() != ptr:
                return False
        return True


_PLANS: weakref.WeakKeyDictionary[nn.Module, _CompiledMLP] = weakref.WeakKeyDictionary()


def compile_mlp(module: nn.Module) -> _CompiledMLP:
    """The cached compiled form of `module` (rebuilt when its parameters' storage changed)."""
    compiled = _PLANS.get(module)
    if compiled is None or not compiled.fresh():
        compiled = _CompiledMLP(module)
        _PLANS[module] = compiled
    return compiled


def mlp_forward(x: Any, module: nn.Module, *, backend: str = "auto") -> Any:
    """Inference-only forward of an `nn.Sequential` of Linear and Tanh/ReLU/Identity layers.

    Args:
        x: (n, in) inputs: a torch tensor (a tensor comes back) or an array-like (a float32
            NumPy array comes back).
        module: the MLP; its CPU float32 parameters are read in place, never copied (a
            module on another device runs in torch there, the output coming back to x's).
        backend: "auto" (Rust up to `RUST_MLP_MAX_WORK` rows × multiply-adds, torch beyond,
            and torch for modules Rust cannot run), "rust" (TypeError if it cannot) or "torch".
    """
    if backend != "auto" and backend not in ("rust", "torch"):
        raise ValueError(f"backend must be 'auto', 'rust' or 'torch', got {backend!r}")
    compiled = compile_mlp(module)
    plan = compiled.plan
    is_tensor = isinstance(x, torch.Tensor)
    if (
        backend == "auto"
        and is_tensor
        and x.ndim == 2
        and x.shape[0] * compiled.flops_per_row > RUST_MLP_MAX_WORK
    ):
        backend = "torch"  # large batches go straight to torch, without touching the input
    if backend != "torch" and plan is not None and (not is_tensor or x.device.type == "cpu"):
        xs = as_f32(x.detach().numpy() if is_tensor else x, "x")
        if xs.ndim == 1:
            xs = xs.reshape(1, -1)
        if backend == "rust" or xs.shape[0] * compiled.flops_per_row <= RUST_MLP_MAX_WORK:
            y = plan.forward(xs)
            return torch.from_numpy(y) if is_tensor else y
    elif backend == "rust":
        raise TypeError(
            f"the rust backend cannot run this module: {compiled.reason or 'input not on the CPU'}"
        )
    with torch.no_grad():
        xt = x if is_tensor else torch.from_numpy(as_f32(x, "x"))
        first = next(module.parameters(), None)
        if first is not None and first.device != xt.device:  # a module on a GPU
            y = module(xt.to(first.device)).to(xt.device)
        else:
            y = module(xt)
    return y if is_tensor else y.numpy()
