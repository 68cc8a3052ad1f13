"""Trajectory, Domain and Demonstrations: validation, summaries, buffers."""

from __future__ import annotations

import re

import numpy as np
import pytest

from dtail.data import Demonstrations, Domain, ReplayBuffer, Trajectory


def make_traj(
    T: int = 5,
    d_s: int = 3,
    d_a: int = 2,
    *,
    discrete: bool = False,
    seed: int = 0,
    task: str = "pendulum",
    domain: Domain | None = None,
    success: bool = True,
    terminal: bool = False,
    rews: bool = True,
) -> Trajectory:
    rng = np.random.default_rng(seed)
    acts = rng.integers(0, 3, size=T) if discrete else rng.normal(size=(T, d_a))
    return Trajectory(
        obs=rng.normal(size=(T + 1, d_s)),
        acts=acts,
        rews=rng.normal(size=T) if rews else None,
        infos=tuple({"success": i == T - 1} for i in range(T)),
        terminal=terminal,
        task=task,
        domain=domain or Domain(),
        success=success,
    )


# -- Domain ------------------------------------------------------------------------------


def test_domain_is_hashable_immutable_and_normalized() -> None:
    a = Domain("heavy", {"body_mass": {"Object": 1}, "geom_friction": {"door": [4, 4, 4]}})
    b = Domain("heavy", {"geom_friction": {"door": (4.0, 4.0, 4.0)}, "body_mass": {"Object": 1.0}})
    assert a == b and hash(a) == hash(b)
    assert {a: 1}[b] == 1
    assert a.overrides["geom_friction"]["door"] == (4.0, 4.0, 4.0)
    assert a != Domain("heavy", {"body_mass": {"Object": 2.0}})
    with pytest.raises(TypeError):
        a.overrides["body_mass"]["Object"] = 3.0  # type: ignore[index]
    with pytest.raises(AttributeError):
        a.name = "other"  # type: ignore[misc]
    assert Domain.from_dict(a.to_dict()) == a
    assert Domain() == Domain("default", {})


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"body_mass": 1.0}, r"overrides\['body_mass'\] must be a mapping"),
        ({"body_mass": {"Object": float("nan")}}, r"\['Object'\] must be finite"),
        ({"body_mass": {"Object": "heavy"}}, r"must be a number"),
        ({"body_mass": {"Object": True}}, r"got a bool"),
        ({"geom_friction": {"door": [[1, 2]]}}, r"1-D sequence"),
        ({"": {"Object": 1.0}}, r"non-empty strings"),
    ],
)
def test_domain_rejects_bad_overrides(overrides: dict, match: str) -> None:
    with pytest.raises((TypeError, ValueError), match=match):
        Domain("x", overrides)


def test_domain_name_required() -> None:
    with pytest.raises(ValueError, match=r"Domain\.name"):
        Domain("")


# -- Trajectory --------------------------------------------------------------------------


def test_trajectory_converts_copies_and_freezes() -> None:
    obs = np.arange(12, dtype=np.float64).reshape(4, 3)
    acts = np.ones((3, 2), dtype=np.float64)
    traj = Trajectory(obs=obs, acts=acts, rews=[1, 2, 3], task="pendulum")
    assert traj.obs.dtype == np.float32 and traj.acts.dtype == np.float32
    assert traj.rews is not None and traj.rews.dtype == np.float32
    assert len(traj) == 3 and traj.ret == 6.0
    assert traj.obs_dim == 3 and traj.act_dim == 2 and not traj.discrete
    obs[0, 0] = 99.0
    assert traj.obs[0, 0] == 0.0, "the trajectory must own a copy"
    with pytest.raises(ValueError):
        traj.obs[0, 0] = 1.0
    with pytest.raises(AttributeError):
        traj.task = "cartpole"  # type: ignore[misc]
    assert traj.domain == Domain() and traj.infos == () and not traj.terminal


def test_discrete_actions_are_int64_indices() -> None:
    traj = Trajectory(obs=np.zeros((4, 2)), acts=np.array([0, 1, 1], np.int32), task="cartpole")
    assert traj.acts.dtype == np.int64 and traj.acts.shape == (3,)
    assert traj.discrete and traj.act_dim == 1 and traj.ret is None


@pytest.mark.parametrize(
    ("kwargs", "exc", "message"),
    [
        (
            {"obs": np.zeros((11, 2)), "acts": np.zeros((9, 2))},
            ValueError,
            "acts must have shape (T, d_a) with T = len(obs) - 1 = 10, got (9, 2)",
        ),
        (
            {"obs": np.zeros(5), "acts": np.zeros((4, 1))},
            ValueError,
            "obs must have shape (T+1, d_s)",
        ),
        ({"obs": np.zeros((1, 2)), "acts": np.zeros((0, 1))}, ValueError, "T >= 1"),
        (
            {"obs": np.zeros((4, 2)), "acts": np.zeros(3)},
            ValueError,
            "acts must have shape (T, d_a) with T = len(obs) - 1 = 3, got (3,)",
        ),
        (
            {"obs": np.zeros((4, 2)), "acts": np.zeros(2, np.int64)},
            ValueError,
            "discrete acts must have shape (T,) with T = len(obs) - 1 = 3, got (2,)",
        ),
        ({"obs": np.zeros((4, 2)), "acts": np.array([0, -1, 2])}, ValueError, "indices >= 0"),
        (
            {"obs": np.zeros((4, 2)), "acts": np.zeros((3, 1)), "rews": np.zeros(4)},
            ValueError,
            "rews must have shape (T,) with T = len(obs) - 1 = 3, got (4,)",
        ),
        (
            {"obs": np.full((4, 2), np.nan), "acts": np.zeros((3, 1))},
            ValueError,
            "obs must be finite",
        ),
        (
            {"obs": np.full((4, 2), 1e300), "acts": np.zeros((3, 1))},
            ValueError,
            "obs must be finite",
        ),
        (
            {"obs": np.zeros((4, 2)), "acts": np.full((3, 1), np.inf)},
            ValueError,
            "acts must be finite",
        ),
        (
            {"obs": np.zeros((4, 2)), "acts": np.zeros((3, 1)), "rews": [0, np.nan, 0]},
            ValueError,
            "rews must be finite",
        ),
        (
            {"obs": np.array([["a", "b"]] * 4), "acts": np.zeros((3, 1))},
            TypeError,
            "obs must hold real numbers",
        ),
        (
            {"obs": np.zeros((4, 2)), "acts": np.zeros((3, 1)), "infos": [{}]},
            ValueError,
            "infos must be empty or hold T = len(obs) - 1 = 3 dicts, got 1",
        ),
        (
            {"obs": np.zeros((4, 2)), "acts": np.zeros((3, 1)), "infos": [{}, {}, 3]},
            TypeError,
            "infos[2] must be a dict",
        ),
        (
            {"obs": np.zeros((4, 2)), "acts": np.zeros((3, 1)), "terminal": 1},
            TypeError,
            "terminal must be a bool",
        ),
        ({"obs": np.zeros((4, 2)), "acts": np.zeros((3, 1)), "task": ""}, ValueError, "task"),
        (
            {"obs": np.zeros((4, 2)), "acts": np.zeros((3, 1)), "domain": "heavy"},
            TypeError,
            "domain must be a Domain",
        ),
    ],
)
def test_trajectory_validation_names_field_and_shape(
    kwargs: dict, exc: type[Exception], message: str
) -> None:
    kwargs = {"task": "pendulum", **kwargs}
    with pytest.raises(exc, match=re.escape(message)):
        Trajectory(**kwargs)


def test_trajectory_is_keyword_only() -> None:
    with pytest.raises(TypeError):
        Trajectory(np.zeros((2, 1)), np.zeros((1, 1)))  # type: ignore[misc]


# -- Demonstrations ----------------------------------------------------------------------


def make_demos(n: int = 4, **kwargs) -> Demonstrations:
    trajs = [make_traj(T=3 + i, seed=i, success=i % 2 == 0, **kwargs) for i in range(n)]
    return Demonstrations(trajs, expert="ppo", seed=7, env_spec={"horizon": 200})


def test_demonstrations_summaries() -> None:
    demos = make_demos(4)
    assert len(demos) == 4 and demos.task == "pendulum" and demos.domain == Domain()
    assert demos.n_transitions == 3 + 4 + 5 + 6
    assert demos.obs_dim == 3 and demos.act_dim == 2 and not demos.discrete
    assert demos.n_actions is None
    assert demos.success_rate == 0.5
    np.testing.assert_allclose(demos.returns, [t.ret for t in demos])
    assert [len(t) for t in demos] == [3, 4, 5, 6]
    assert isinstance(demos[1], Trajectory) and len(demos[1]) == 4
    sliced = demos[1:3]
    assert isinstance(sliced, Demonstrations) and len(sliced) == 2
    assert sliced.expert == "ppo" and sliced.seed == 7 and sliced.created == demos.created
    ok = demos.filter_successful()
    assert len(ok) == 2 and ok.success_rate == 1.0
    assert demos.dtail_version and demos.created
    assert "pendulum" in repr(demos)


def test_filter_successful_with_none_raises() -> None:
    demos = Demonstrations([make_traj(success=False)], expert="ppo")
    with pytest.raises(ValueError, match="none of the 1 trajectories"):
        demos.filter_successful()


def test_returns_need_rewards() -> None:
    demos = Demonstrations([make_traj(), make_traj(rews=False)], expert="ppo")
    with pytest.raises(ValueError, match=r"trajectories\[1\] has no rewards"):
        _ = demos.returns


def test_discrete_n_actions() -> None:
    demos = Demonstrations([make_traj(discrete=True, seed=s) for s in range(3)], expert="ppo")
    assert demos.discrete and demos.act_dim == 1
    assert demos.n_actions == 1 + max(int(t.acts.max()) for t in demos)
    given = Demonstrations(
        [make_traj(discrete=True)], expert="ppo", env_spec={"n_actions": 5, "discrete": True}
    )
    assert given.n_actions == 5


@pytest.mark.parametrize(
    ("other", "message"),
    [
        (make_traj(task="cartpole"), "trajectories[1] is of task 'cartpole' but trajectories[0]"),
        (
            make_traj(domain=Domain("heavy", {"body_mass": {"Object": 1.0}})),
            "trajectories[1] is of domain heavy",
        ),
        (make_traj(d_s=4), "trajectories[1] has obs of shape (T+1, 4) but trajectories[0] has"),
        (make_traj(d_a=3), "trajectories[1] has acts of shape (T, 3) but trajectories[0] has"),
        (make_traj(discrete=True), "trajectories[1] has discrete (T,) actions"),
    ],
)
def test_demonstrations_must_agree(other: Trajectory, message: str) -> None:
    with pytest.raises(ValueError, match=re.escape(message)):
        Demonstrations([make_traj(), other], expert="ppo")


def test_demonstrations_validation() -> None:
    with pytest.raises(ValueError, match="at least one trajectory"):
        Demonstrations([], expert="ppo")
    with pytest.raises(TypeError, match=r"trajectories\[0\] must be a Trajectory"):
        Demonstrations([object()], expert="ppo")  # type: ignore[list-item]
    with pytest.raises(ValueError, match="expert"):
        Demonstrations([make_traj()], expert="")
    with pytest.raises(TypeError, match="seed"):
        Demonstrations([make_traj()], expert="ppo", seed=1.5)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="env_spec must be JSON-able"):
        Demonstrations([make_traj()], expert="ppo", env_spec={"x": object()})
    with pytest.raises(ValueError, match=r"env_spec\['obs_dim'\] is 4 but the trajectories"):
        Demonstrations([make_traj()], expert="ppo", env_spec={"obs_dim": 4})
    with pytest.raises(ValueError, match="created"):
        Demonstrations([make_traj()], expert="ppo", created="yesterday")
    with pytest.raises(TypeError):
        Demonstrations([make_traj()], "ppo")  # type: ignore[misc]


def test_env_spec_is_a_private_copy() -> None:
    spec = {"horizon": 200, "shape": (3,)}
    demos = Demonstrations([make_traj()], expert="ppo", env_spec=spec)
    spec["horizon"] = 1
    assert demos.env_spec == {"horizon": 200, "shape": [3]}


def test_check_compatible_messages() -> None:
    demos = make_demos(2)
    demos.check_compatible(task="pendulum", obs_dim=3, act_dim=2, discrete=False)
    with pytest.raises(
        ValueError, match="demonstrations are of task 'pendulum' but 'cartpole' was expected"
    ):
        demos.check_compatible(task="cartpole")
    with pytest.raises(ValueError, match=re.escape("obs of shape (T+1, 3) but (T+1, 4)")):
        demos.check_compatible(obs_dim=4)
    with pytest.raises(ValueError, match=re.escape("acts of shape (T, 2) but act_dim 1")):
        demos.check_compatible(act_dim=1)
    with pytest.raises(ValueError, match="continuous actions but discrete were expected"):
        demos.check_compatible(discrete=True)
    with pytest.raises(ValueError, match="domain default but heavy"):
        demos.check_compatible(domain=Domain("heavy"))


# -- to_buffer ---------------------------------------------------------------------------


def test_to_buffer_fills_rows_with_episode_t_task() -> None:
    trajs = [
        make_traj(T=3, seed=0, terminal=True),
        make_traj(T=2, seed=1, terminal=False, rews=False),
    ]
    demos = Demonstrations(trajs, expert="ppo")
    buf = demos.to_buffer(task_id=4, seed=1)
    assert isinstance(buf, ReplayBuffer)
    assert len(buf) == buf.capacity == 5 and buf.obs_dim == 3 and buf.act_dim == 2
    np.testing.assert_array_equal(buf.obs, np.concatenate([t.obs[:-1] for t in trajs]))
    np.testing.assert_array_equal(buf.next_obs, np.concatenate([t.obs[1:] for t in trajs]))
    np.testing.assert_array_equal(buf.act, np.concatenate([t.acts for t in trajs]))
    assert trajs[0].rews is not None
    np.testing.assert_array_equal(buf.rew, np.concatenate([trajs[0].rews, np.zeros(2)]))
    np.testing.assert_array_equal(buf.done, [0, 0, 1, 0, 0])
    np.testing.assert_array_equal(buf.episode, [0, 0, 0, 1, 1])
    np.testing.assert_array_equal(buf.t, [0, 1, 2, 0, 1])
    np.testing.assert_array_equal(buf.task, [4] * 5)


def test_to_buffer_discrete_and_append() -> None:
    demos = Demonstrations([make_traj(discrete=True, seed=s) for s in range(2)], expert="ppo")
    buf = ReplayBuffer(100, demos.obs_dim, 1, seed=0)
    demos.to_buffer(buffer=buf, task_id=0)
    demos.to_buffer(buffer=buf, task_id=1, episode_offset=2)
    assert len(buf) == 2 * demos.n_transitions
    acts = np.concatenate([t.acts for t in demos]).astype(np.float32)
    np.testing.assert_array_equal(buf.act[:, 0], np.concatenate([acts, acts]))
    assert buf.tasks() == [0, 1]
    np.testing.assert_array_equal(np.unique(buf.episode), [0, 1, 2, 3])
    with pytest.raises(ValueError, match="buffer has obs_dim 3 and act_dim 2"):
        demos.to_buffer(buffer=ReplayBuffer(10, 3, 2, seed=0))
