"""The thesis's Figures 3.4–3.6 for a domain-adaptation run: the expert's and the learner's
action and velocity over one episode, against normalized time t/H (the two domains' horizons
differ: Pendulum 200, Acrobot and CartPole 500).

`learner_episode` rolls out one deterministic episode of a policy (the first evaluation
seed); `plot_domain_episode` draws it next to an expert-domain demonstration.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["VELOCITY", "learner_episode", "plot_domain_episode"]

#: Task → (observation index, label) of the velocity the figures show.
VELOCITY: dict[str, tuple[int, str]] = {
    "pendulum": (2, "angular velocity θ̇"),
    "acrobot": (4, "θ̇₁ (first link)"),
    "cartpole": (3, "pole angular velocity θ̇"),
    "cartpole-continuous": (3, "pole angular velocity θ̇"),
}


def learner_episode(
    policy: Any, task: Mapping[str, Any], *, seed: int
) -> tuple[np.ndarray, np.ndarray]:
    """(observations (T+1, d_s), actions (T, ...)) of one deterministic episode of `policy`
    in `task`, reset with the first evaluation seed of `seed` (`dtail.eval.eval_seed`)."""
    from dtail.envs import make_env
    from dtail.eval import eval_seed

    start = eval_seed(seed, 0)
    env = make_env(str(task["name"]), seed=start, physics=task.get("physics") or None)
    try:
        obs, _ = env.reset(seed=start)
        observations, actions = [obs], []
        done = False
        while not done:
            action, _ = policy.predict(obs, deterministic=True)
            action = np.asarray(action)
            if env.action_space.shape == ():  # Discrete
                action = np.int64(action.reshape(()))
            obs, _, terminated, truncated, _ = env.step(action)
            observations.append(obs)
            actions.append(action)
            done = bool(terminated or truncated)
    finally:
        env.close()
    return np.asarray(observations), np.asarray(actions)


def _series(ax: Any, values: np.ndarray, label: str, *, steps: bool, horizon: int) -> None:
    t = np.arange(len(values)) / horizon
    if steps:
        ax.step(t, values, where="post", label=label)
    else:
        ax.plot(t, values, label=label)


def plot_domain_episode(
    expert: tuple[np.ndarray, np.ndarray],
    learner: tuple[np.ndarray, np.ndarray],
    path: str | os.PathLike[str],
    *,
    tasks: tuple[str, str],
    title: str,
) -> Path:
    """A PNG of the expert's (left) and the learner's (right) action (top) and velocity
    (bottom, `VELOCITY`; left out for a task without one) over one episode each.

    Args:
        expert: (observations, actions) of an expert-domain demonstration.
        learner: (observations, actions) of a learner-domain episode.
        path: the PNG to write.
        tasks: (expert task, learner task) names.
        title: the figure's title.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from dtail.envs import get_task

    fig = Figure(figsize=(10, 6), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 2, sharex=True)
    for col, ((obs, acts), name, role) in enumerate(
        zip((expert, learner), tasks, ("expert", "learner"), strict=True)
    ):
        acts = np.asarray(acts)
        h = get_task(name).horizon
        discrete = acts.ndim == 1 and np.issubdtype(acts.dtype, np.integer)
        if discrete:
            _series(axes[0, col], acts.astype(np.float64), "action index", steps=True, horizon=h)
        else:
            for k in range(acts.reshape(len(acts), -1).shape[1]):
                _series(
                    axes[0, col],
                    acts.reshape(len(acts), -1)[:, k],
                    f"a[{k}]",
                    steps=False,
                    horizon=h,
                )
        axes[0, col].set_title(f"{role}: {name} ({len(acts)} of {h} steps)")
        axes[0, col].set_ylabel("action")
        axes[0, col].legend(fontsize=7)
        if name in VELOCITY:
            index, label = VELOCITY[name]
            _series(axes[1, col], np.asarray(obs)[:, index], label, steps=False, horizon=h)
            axes[1, col].set_ylabel(label)
        else:
            axes[1, col].set_axis_off()
        axes[1, col].set_xlabel("normalized time t / H")
        axes[1, col].set_xlim(0, 1)
    fig.suptitle(title)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    return out
