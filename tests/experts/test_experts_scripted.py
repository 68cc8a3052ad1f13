"""Meta-World's scripted policies as experts."""

from __future__ import annotations

import numpy as np
import pytest

from dtail.envs import is_success
from dtail.experts import collect_demos, scripted_expert, scripted_tasks


def test_window_open_collects_successful_demos() -> None:
    demos = collect_demos(
        scripted_expert("window-open"), "window-open", n=2, seed=0, max_attempts=3, progress=False
    )
    assert len(demos) == 2 and demos.expert == "scripted" and demos.task == "window-open"
    for traj in demos:
        assert traj.success and is_success("window-open", traj)
        assert traj.obs.shape == (501, 39) and traj.acts.shape == (500, 4)
        assert np.all(np.abs(traj.acts) <= 1.0)
        assert any(info["success"] for info in traj.infos)
    assert demos.env_spec["act_dim"] == 4 and demos.env_spec["horizon"] == 500


def test_predict_interface() -> None:
    expert = scripted_expert("window-close")
    obs = np.zeros(39)
    obs[4:7] = [0.1, 0.7, 0.2]
    action, state = expert.predict(obs, deterministic=True)
    assert action.shape == (4,) and action.dtype == np.float32 and state is None
    batch, _ = expert.predict(np.stack([obs, obs]))
    assert batch.shape == (2, 4)
    np.testing.assert_array_equal(batch[0], action)
    with pytest.raises(ValueError, match="shape"):
        expert.predict(np.zeros((1, 1, 39)))


def test_every_metaworld_task_has_one() -> None:
    names = scripted_tasks()
    assert len(names) == 50 and "mw-hammer" in names and "window-open" in names


@pytest.mark.parametrize(
    ("name", "hint"),
    [("door", "mpc_expert"), ("window-opn", "window-open"), ("pendulum", "Meta-World")],
)
def test_unknown_names(name: str, hint: str) -> None:
    with pytest.raises(ValueError, match=hint):
        scripted_expert(name)
