"""Small wrappers shared by every dtail env (success and physics live in their own modules)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
from gymnasium.utils import RecordConstructorArgs

__all__ = ["FirstResetSeed"]


class FirstResetSeed(gym.Wrapper[Any, Any, Any, Any], RecordConstructorArgs):
    """Uses ``seed`` for the first ``reset()`` that is called without one.

    So ``make_env(name, seed=s).reset()`` equals ``make_env(name).reset(seed=s)``, and a
    vector env reset without seeds starts sub-env i from its own seed. Later unseeded resets
    continue the env's random stream, as in gymnasium. The seed is readable as
    ``env.get_wrapper_attr("initial_seed")``.

    Args:
        env: the environment.
        seed: the seed of the first reset; ``None`` leaves resets untouched.
    """

    def __init__(self, env: gym.Env[Any, Any], *, seed: int | None) -> None:
        RecordConstructorArgs.__init__(self, seed=seed)
        gym.Wrapper.__init__(self, env)
        self.initial_seed = seed
        self._pending = seed

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        if seed is None:
            seed = self._pending
        self._pending = None
        return self.env.reset(seed=seed, options=options)
