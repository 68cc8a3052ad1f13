"""CartPole with a continuous push: gymnasium's CartPole-v1 physics, Box(1) action."""

from __future__ import annotations

from typing import Any, SupportsFloat

import numpy as np
from gymnasium import spaces
from gymnasium.envs.classic_control.cartpole import CartPoleEnv

__all__ = ["CartPoleContinuousEnv"]


class CartPoleContinuousEnv(CartPoleEnv):
    """CartPole-v1 with action ``a`` in Box(-1, 1, (1,)) and force ``10 · clip(a, -1, 1)``.

    The physics is gymnasium's own `CartPoleEnv.step`, not a re-derivation: each step sets
    the push magnitude ``force_mag = 10 · |clip(a)|`` and calls the discrete step with the
    push direction (right for a > 0). For ``a = ±1`` the force is exactly ±10, so the env
    reproduces CartPole-v1 (same seed, actions 1 / 0) bit for bit: observations, rewards,
    terminations. Reset, rewards, thresholds and rendering are CartPole-v1's.

    Args:
        sutton_barto_reward: as in `CartPoleEnv`.
        render_mode: as in `CartPoleEnv`.
    """

    FORCE_SCALE = 10.0

    def __init__(self, sutton_barto_reward: bool = False, render_mode: str | None = None) -> None:
        super().__init__(sutton_barto_reward=sutton_barto_reward, render_mode=render_mode)
        self._push_direction = spaces.Discrete(2)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)

    def step(self, action: Any) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        values = np.asarray(action, dtype=np.float64)
        if values.size != 1 or not np.isfinite(values).all():
            raise ValueError(f"action must be one finite float, got {action!r}")
        push = float(np.clip(values.reshape(()), -1.0, 1.0))
        # CartPoleEnv.step checks its action against self.action_space and applies
        # +force_mag for action 1, -force_mag for action 0.
        box = self.action_space
        self.action_space = self._push_direction  # type: ignore[assignment]
        self.force_mag = self.FORCE_SCALE * abs(push)
        try:
            return super().step(int(push > 0.0))
        finally:
            self.action_space, self.force_mag = box, self.FORCE_SCALE
