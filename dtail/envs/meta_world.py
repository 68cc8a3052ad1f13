"""Meta-World v3 tasks, built MT1-style (one task, goals from metaworld's task list).

`make_mt1_env` is the gymnasium entry point of every dtail Meta-World entry. It builds
``metaworld.MT1(env_name, seed=seed)`` (50 goal variations of the task, drawn by metaworld
with ``seed``), instantiates the task's class and wraps it in `MT1TaskSampling`, which on
every reset picks one of those 50 tasks with the env's ``np_random`` (reseeded by
``reset(seed=...)``), so seeded resets are reproducible and different seeds see different
goals.

Observation space. The v3 classes build ``observation_space`` at construction, while the
env is still partially observable (goal entries ``obs[36:39]`` declared as exactly 0); the
MT1 task then makes the goal observable and the env emits the goal position there, so the
shipped space rejects every observation (``check_env`` fails at reset). The env itself clips
step observations to its recomputed goal-observable space (``sawyer_observation_space``:
hand xyz in ``_HAND_SPACE``, gripper in [-1, 1], object entries unbounded, goal in the task's
``goal_space``). `MT1TaskSampling` declares that space. Measured in docs/envs.md: reset
observations of all 50 v3 tasks × 50 goals lie inside it.

metaworld is imported only when these functions run.
"""

from __future__ import annotations

import functools
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding

__all__ = ["MT1TaskSampling", "make_mt1_env", "v3_env_names"]

#: Short dtail names that differ from "<metaworld name> minus -v3" (clashes with other tasks).
RENAMED: dict[str, str] = {"hammer-v3": "mw-hammer"}


@functools.cache
def v3_env_names() -> dict[str, str]:
    """``{dtail short name: metaworld v3 name}``, e.g. ``"window-open" -> "window-open-v3"``.

    Derived from ``metaworld.ALL_V3_ENVIRONMENTS``; ``hammer-v3`` becomes ``mw-hammer``
    because ``hammer`` is the Adroit hammer task.
    """
    import metaworld

    return {
        RENAMED.get(full, full.removesuffix("-v3")): full for full in metaworld.ALL_V3_ENVIRONMENTS
    }


#: The seed of metaworld's draw of a task's 50 goals for envs built without a seed. Before
#: 2026-12-16 those envs drew their goals from fresh entropy, so two envs of one task, and two
#: runs of one seed, saw different goals (window positions within a few cm).
GOALS_SEED = 0


class MT1TaskSampling(gym.Wrapper[Any, Any, Any, Any]):
    """Picks a Meta-World task (goal) at every reset and declares the true observation space.

    Args:
        env: a raw Meta-World v3 env (a ``SawyerXYZEnv``).
        tasks: its MT1 train tasks (``metaworld.MT1(...).train_tasks``).
    """

    def __init__(self, env: gym.Env[Any, Any], tasks: list[Any]) -> None:
        if not tasks:
            raise ValueError("MT1TaskSampling needs at least one Meta-World task")
        super().__init__(env)
        self.tasks = list(tasks)
        base: Any = env.unwrapped
        base.set_task(self.tasks[0])  # makes the goal observable; recomputes the space
        space = base.sawyer_observation_space
        self.observation_space = gym.spaces.Box(space.low, space.high, dtype=np.float64)
        self.task_index = 0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        base: Any = self.env.unwrapped
        if seed is not None:
            # Meta-World's reset ignores its seed argument; seed the env as gymnasium does.
            base.np_random, _ = seeding.np_random(seed)
        self.task_index = int(base.np_random.integers(len(self.tasks)))
        base.set_task(self.tasks[self.task_index])
        return self.env.reset(options=options)


def make_mt1_env(env_name: str, seed: int | None = None, **kwargs: Any) -> gym.Env[Any, Any]:
    """A Meta-World v3 task, MT1-style (the gymnasium entry point of the dtail entries).

    Args:
        env_name: metaworld v3 name, e.g. ``"window-open-v3"``.
        seed: seeds metaworld's draw of the 50 goals (``MT1(env_name, seed=seed)``) and the
            env's ``np_random``; ``None``: the goals of `GOALS_SEED` (so that every env built
            without a seed is the same task, and ``reset(seed=s)`` the same episode) and an
            unseeded ``np_random`` until the first seeded reset.
        **kwargs: passed to the task class (``render_mode``, ``camera_name``, ``width``, …).
    """
    import metaworld

    benchmark = metaworld.MT1(env_name, seed=GOALS_SEED if seed is None else seed)
    env = benchmark.train_classes[env_name](**kwargs)
    if seed is not None:
        env.np_random, _ = seeding.np_random(seed)
    return MT1TaskSampling(env, benchmark.train_tasks)
