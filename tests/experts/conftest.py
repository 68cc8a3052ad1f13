"""Shared helpers of the expert tests."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import torch


class RandomExpert:
    """Uniform random actions from a seeded generator (a deliberately bad expert)."""

    kind = "random"

    def __init__(self, action_space: Any, seed: int = 0) -> None:
        self.space = action_space
        self.space.seed(seed)

    def predict(
        self, obs: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True
    ) -> tuple[Any, None]:
        return np.asarray(self.space.sample()), None


class ConstantExpert:
    """Always the same action."""

    def __init__(self, action: Any) -> None:
        self.action = np.asarray(action)

    def predict(self, obs: Any, **kwargs: Any) -> tuple[Any, None]:
        return self.action, None


@pytest.fixture(autouse=True)
def _one_torch_thread() -> Any:
    """Small MLPs train fastest on one thread (and leave the other core to other jobs)."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
