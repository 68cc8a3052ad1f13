"""Scripted experts: the hand-written policies Meta-World ships (``metaworld.policies``).

`scripted_expert(name)` maps a dtail Meta-World name (``window-open``, ``mw-hammer``…) to its
v3 name and the policy class in ``metaworld.policies.ENV_POLICY_MAP`` and wraps it in a
`ScriptedExpert` with SB3's ``predict`` interface.
"""

from __future__ import annotations

import difflib
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["ScriptedExpert", "scripted_expert", "scripted_tasks"]


class ScriptedExpert:
    """A deterministic hand-written policy with an SB3-style ``predict``.

    Args:
        task: the dtail task name.
        policy: an object with ``get_action(obs) -> action`` (a Meta-World ``Policy``).
        low, high: action bounds; actions are clipped to them.

    Attributes:
        kind: ``"scripted"`` (recorded as the expert of collected demonstrations).
    """

    kind = "scripted"

    def __init__(self, task: str, policy: Any, *, low: float = -1.0, high: float = 1.0) -> None:
        self.task = task
        self.policy = policy
        self.low = low
        self.high = high

    def __repr__(self) -> str:
        return f"ScriptedExpert(task={self.task!r}, policy={type(self.policy).__name__})"

    def _act(self, obs: NDArray[Any]) -> NDArray[np.float32]:
        action = np.asarray(self.policy.get_action(np.asarray(obs, dtype=np.float64)))
        return np.clip(action, self.low, self.high).astype(np.float32)

    def predict(
        self,
        observation: NDArray[Any],
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float32], None]:
        """The scripted action for ``observation`` (one ``(d,)`` or a batch ``(n, d)``).

        ``state``, ``episode_start`` and ``deterministic`` are accepted for SB3
        compatibility; the policy is deterministic and stateless.

        Returns:
            ``(action, None)``: ``(act_dim,)`` or ``(n, act_dim)`` float32 in [low, high].
        """
        del state, episode_start, deterministic
        obs = np.asarray(observation)
        if obs.ndim == 1:
            return self._act(obs), None
        if obs.ndim == 2:
            return np.stack([self._act(o) for o in obs]), None
        raise ValueError(f"observation must have shape (d,) or (n, d), got {obs.shape}")


def scripted_tasks() -> list[str]:
    """dtail task names that have a scripted expert (the Meta-World v3 tasks)."""
    from metaworld.policies import ENV_POLICY_MAP

    from dtail.envs.meta_world import v3_env_names

    return [name for name, full in v3_env_names().items() if full in ENV_POLICY_MAP]


def scripted_expert(name: str) -> ScriptedExpert:
    """Meta-World's scripted policy for task ``name``, e.g. ``scripted_expert("window-open")``.

    Raises:
        ValueError: ``name`` is not a Meta-World task with a shipped policy (the message
            lists close matches).
    """
    from metaworld.policies import ENV_POLICY_MAP

    from dtail.envs.meta_world import v3_env_names

    full = v3_env_names().get(name)
    if full is None or full not in ENV_POLICY_MAP:
        known = scripted_tasks()
        close = difflib.get_close_matches(str(name), known, n=3)
        hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
        from dtail.experts.mpc import mpc_tasks

        if name in mpc_tasks() or name in ("door-friction4", "hammer-mass1"):
            hint = (
                f" ({name!r} is an Adroit task: use dtail.experts.adroit_expert, or mpc_expert)"
                + hint
            )
        raise ValueError(
            f"no scripted expert for {name!r}{hint} Scripted experts exist for the Meta-World "
            f"v3 tasks: {', '.join(known)}"
        )
    policy_class: Any = ENV_POLICY_MAP[full]
    return ScriptedExpert(name, policy_class())
