"""Environments: the task registry, domain-shift variants and success definitions.

``make_env(name, seed=..., physics=...)`` builds any registered task (`task_names`,
`list_tasks`): classic control (``pendulum``, ``cartpole``, ``cartpole-continuous``,
``acrobot``), every Meta-World v3 task by its short name (``window-open``, ``drawer-open``…;
Meta-World's ``hammer-v3`` is ``mw-hammer``), the Adroit ``door`` and ``hammer`` and their
thesis variants ``door-friction4`` and ``hammer-mass1``. ``is_success(name, trajectory)``
applies the task's success rule; every env also reports ``info["is_success"]`` at the end of
each episode. The applied physics overrides are ``env.get_wrapper_attr("physics")``.

Importing this package does not import Meta-World, gymnasium-robotics or MuJoCo.
See docs/envs.md.
"""

from dtail.envs.physics import OVERRIDE_KINDS, Physics, PhysicsOverrides, apply_physics
from dtail.envs.registry import (
    TaskEntry,
    TaskInfo,
    env_spec,
    get_task,
    is_success,
    list_tasks,
    make_env,
    make_vec_env,
    task_names,
)
from dtail.envs.success import (
    CosineAboveForLastSteps,
    EpisodeSuccess,
    InfoFlagCount,
    InfoFlagEver,
    SuccessRule,
    SurvivesSteps,
    Terminates,
    TrajectoryLike,
)

__all__ = [
    "OVERRIDE_KINDS",
    "CosineAboveForLastSteps",
    "EpisodeSuccess",
    "InfoFlagCount",
    "InfoFlagEver",
    "Physics",
    "PhysicsOverrides",
    "SuccessRule",
    "SurvivesSteps",
    "TaskEntry",
    "TaskInfo",
    "Terminates",
    "TrajectoryLike",
    "apply_physics",
    "env_spec",
    "get_task",
    "is_success",
    "list_tasks",
    "make_env",
    "make_vec_env",
    "task_names",
]
