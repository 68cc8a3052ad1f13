"""Meta-World envs built without a seed are one task: the same reset seed gives the same
episode in every env and every process (before the fix each env drew its 50 goals from
fresh entropy, so runs of one seed differed)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np

from dtail.envs import make_env
from dtail.envs.meta_world import GOALS_SEED

_FIRST_OBS = (
    "import numpy as np; from dtail.envs import make_env; e = make_env('window-close'); "
    "print(repr(e.reset(seed=5)[0].round(6).tolist()))"
)


def test_envs_of_one_task_agree_on_every_seeded_reset() -> None:
    a, b = make_env("window-close"), make_env("window-close")
    for seed in (0, 5, 17):
        oa, _ = a.reset(seed=seed)
        ob, _ = b.reset(seed=seed)
        np.testing.assert_array_equal(oa, ob)
    act = np.zeros(a.action_space.shape, np.float32)
    np.testing.assert_array_equal(a.step(act)[0], b.step(act)[0])
    # the goal varies with the reset seed (50 goals), not with the env
    goals = {tuple(np.round(a.reset(seed=s)[0][-3:], 6)) for s in range(8)}
    assert len(goals) > 1
    assert GOALS_SEED == 0


def test_two_processes_see_the_same_episode(tmp_path) -> None:
    outs = [
        subprocess.run(
            [sys.executable, "-c", _FIRST_OBS],
            capture_output=True,
            text=True,
            check=True,
            cwd=tmp_path,  # outside the checkout: the installed package
        ).stdout
        for _ in range(2)
    ]
    assert outs[0] == outs[1] and outs[0].startswith("[")
