"""GAMA-PA (`dtail.baselines.GAMAPA`): shapes, the alignment loss falls, a known map is
recovered on a mirrored CartPole pair (s → −s, a → −a), save / load, bit-exact resume,
named errors for a wrong alignment set, bad demonstrations and a foreign checkpoint."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
import torch

from dtail.baselines import BC, GAMAPA, GAMAConfig
from dtail.baselines.alignment_tasks import ALIGNMENT_PAIRS, alignment_set, scripted_demos
from dtail.data import Demonstrations
from dtail.envs import make_env

TINY = {"hidden": [16], "state_map_hidden": [16], "action_map_hidden": [8], "batch_size": 32}


class Mirrored(gym.Wrapper):
    """CartPole (continuous) seen and driven mirrored: observation −s, action −a."""

    task_name = "cartpole-mirrored"

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return -obs, info

    def step(self, action):
        obs, r, term, trunc, info = self.env.step(-np.asarray(action))
        return -obs, r, term, trunc, info


def mirrored(demos: Demonstrations) -> Demonstrations:
    return demos._with(
        [dataclasses.replace(t, obs=-t.obs, acts=-t.acts, task="cartpole-mirrored") for t in demos]
    )


def mirror_pairs(n: int = 4) -> list[tuple[Demonstrations, Demonstrations]]:
    """The same physical alignment tasks in CartPole and mirrored CartPole."""
    x = "cartpole-continuous"
    return [
        (
            scripted_demos(x, t, n=n, seed=10 * k),
            mirrored(scripted_demos(x, t, n=n, seed=10 * k + 5)),
        )
        for k, t in enumerate(("lean:-0.1", "lean:0.1", "swing:0.1"))
    ]


@pytest.fixture(autouse=True)
def one_thread():
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(scope="module")
def pc_set():
    return alignment_set("pendulum", "cartpole", n=2, seed=0)


@pytest.fixture(scope="module")
def pendulum_demos():
    return scripted_demos("pendulum", "lean:0.0", n=2, seed=3)


def test_alignment_sets_are_cheap_and_fit_their_domains() -> None:
    for (x, y), tasks in ALIGNMENT_PAIRS.items():
        s = alignment_set(x, y, n=2, seed=1)
        assert (s.expert, s.learner) == (x, y) and len(s.tasks) == len(tasks) >= 2
        for t in s.tasks:
            assert t.expert_demos.task == x and t.learner_demos.task == y
            assert len(t.expert_demos) == 2 and len(t.expert_demos[0].acts) >= 50
    # lean tasks really lean to their side (pendulum: sin θ; cartpole: the pole angle)
    left, right = alignment_set("pendulum", "cartpole", n=3, seed=0).tasks
    for task, sign in ((left, -1), (right, 1)):
        pend = np.concatenate([tr.obs[20:] for tr in task.expert_demos])
        cart = np.concatenate([tr.obs[20:] for tr in task.learner_demos])
        assert sign * pend[:, 1].mean() > 0.05 and sign * cart[:, 2].mean() > 0.05


def test_the_adroit_alignment_tasks_stop_short_of_the_target_task() -> None:
    # Table 3.4's pairs: each domain's own scripted expert, stopped and held; never the
    # target task (door open past 1.35 rad, the nail driven)
    grasp, partway = alignment_set("door", "door-friction4", n=2, seed=0).tasks
    for demos in (grasp.expert_demos, grasp.learner_demos):
        assert all(abs(tr.obs[-1][28]) < 0.1 for tr in demos)  # obs[28]: the door's hinge
    for demos in (partway.expert_demos, partway.learner_demos):
        assert all(0.4 < tr.obs[-1][28] < 1.0 for tr in demos)
    low, high = alignment_set("hammer", "hammer-mass1", n=2, seed=0).tasks
    for task in (low, high):
        for demos in (task.expert_demos, task.learner_demos):
            assert demos.obs_dim == 46 and demos.act_dim == 26
            # hammer's dense reward adds 25 (75) with the nail within 2 (1) cm of its goal
            assert all(float(tr.rews.max()) < 20 for tr in demos)
    with pytest.raises(ValueError, match="no scripted alignment controller for task 'lift:x'"):
        scripted_demos("door", "lift:x", n=1, seed=0)


def test_residual_maps_start_at_the_identity_and_need_the_same_spaces(tmp_path) -> None:
    config = {**TINY, "residual_maps": True, "n_align_demos": 1}
    model = GAMAPA("door", "door-friction4", "door->door-friction4", config=config, seed=0)
    obs = np.concatenate([tr.obs for tr in model.alignment.tasks[1].learner_demos])
    act = np.random.default_rng(0).uniform(-0.9, 0.9, size=(5, 28)).astype(np.float32)
    np.testing.assert_allclose(model.map_state(obs), obs, atol=1e-4)
    np.testing.assert_allclose(model.map_action(act), act, atol=1e-5)
    model.fit_alignment(3)
    assert np.abs(model.map_state(obs) - obs).max() > 1e-4  # the residual learns
    back = GAMAPA.load(model.save(tmp_path / "residual.pt"))
    np.testing.assert_array_equal(back.map_state(obs), model.map_state(obs))
    with pytest.raises(ValueError, match="residual_maps needs two domains with the same spaces"):
        GAMAPA("pendulum", "cartpole", "pendulum->cartpole", config=config, seed=0)


def test_shapes_and_discrete_actions(pc_set, pendulum_demos) -> None:
    model = GAMAPA("pendulum", "cartpole", pc_set, config=TINY, seed=0)
    with pytest.raises(RuntimeError, match="call fit_policy first"):
        model.predict(np.zeros(4, np.float32))
    model.fit_alignment(3).fit_policy(pendulum_demos, 2)
    env = make_env("cartpole")
    obs, _ = env.reset(seed=0)
    a, state = model.predict(obs)
    assert state is None and env.action_space.contains(a)
    batch, _ = model.predict(np.stack([obs, obs, -obs]))
    assert batch.shape == (3,) and set(batch.tolist()) <= {0, 1}
    assert model.map_state(np.stack([obs, obs])).shape == (2, 3)
    assert model.iterations == 3 and model.policy_epochs == 2 and len(model.losses) == 3


@pytest.fixture(scope="module")
def mirror_fit():
    """Mirrored CartPole: the true maps are f(s) = −s and g(a) = −a. f and g linear."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    config = {"state_map_hidden": [], "action_map_hidden": [], "batch_size": 64, "map_lr": 3e-3}
    x, y = "cartpole-continuous", Mirrored(make_env("cartpole-continuous"))
    model = GAMAPA(x, y, mirror_pairs(), config=config, seed=0)
    before = model.alignment_loss()
    model.fit_alignment(800)
    torch.set_num_threads(threads)
    return model, before


def test_the_maps_lower_the_alignment_loss(mirror_fit) -> None:
    model, before = mirror_fit
    assert model.alignment_loss() < 0.1 * before
    assert model.losses[-1]["bc"] < 0.1 * model.losses[0]["bc"]


def test_recovers_the_mirror_map(mirror_fit) -> None:
    """f ≈ −s on held-out states (R² per dimension) and g flips the action's sign. BC
    through the odd feedback law alone cannot tell f = +I, g = +I from f = −I, g = −I: the
    per-task discriminators (lean left / right in both domains) do."""
    model, _ = mirror_fit
    x = "cartpole-continuous"
    held = np.concatenate(
        [tr.obs for tr in mirrored(scripted_demos(x, "swing:0.05", n=2, seed=99))]
    )
    fx, want = model.map_state(held), -held
    r2 = 1 - ((fx - want) ** 2).sum(0) / ((want - want.mean(0)) ** 2).sum(0)
    assert (r2 > 0.8).all(), r2
    assert model.map_action(np.array([[0.5]]))[0, 0] < -0.2
    assert model.map_action(np.array([[-0.5]]))[0, 0] > 0.2


def test_save_load_and_bit_exact_resume(tmp_path, pc_set, pendulum_demos) -> None:
    straight = GAMAPA("pendulum", "cartpole", pc_set, config=TINY, seed=2).fit_alignment(8)
    half = GAMAPA("pendulum", "cartpole", pc_set, config=TINY, seed=2)
    half.fit_alignment(5, checkpoint_path=tmp_path / "g.pt", checkpoint_every=2)
    resumed = GAMAPA.load(tmp_path / "g.pt").fit_alignment(3)
    assert resumed.iterations == 8 and resumed.losses == straight.losses
    for m in GAMAPA._MODULES:
        for (k, a), b in zip(
            getattr(straight, m).state_dict().items(),
            getattr(resumed, m).state_dict().values(),
            strict=True,
        ):
            assert torch.equal(a, b), (m, k)
    straight.fit_policy(pendulum_demos, 2).save(tmp_path / "p.pt")
    back = GAMAPA.load(tmp_path / "p.pt")
    obs = np.random.default_rng(0).normal(0, 0.05, (16, 4)).astype(np.float32)
    assert np.array_equal(back.predict(obs)[0], straight.predict(obs)[0])
    assert back.policy_epochs == 2 and isinstance(back.config, GAMAConfig)


def test_a_wrong_alignment_set_is_named_before_work(pc_set) -> None:
    with pytest.raises(ValueError, match=r"is for pendulum → acrobot, but this pair is pendulum"):
        GAMAPA("pendulum", "cartpole", "pendulum->acrobot")
    pa = alignment_set("pendulum", "acrobot", n=1, seed=0)
    with pytest.raises(ValueError, match=r"for pendulum → acrobot, but this pair is pendulum →"):
        GAMAPA("pendulum", "cartpole", pa)
    pairs = [(t.expert_demos, t.learner_demos) for t in pa.tasks]
    with pytest.raises(ValueError, match="pendulum → acrobot"):
        GAMAPA("pendulum", "cartpole", pairs)
    with pytest.raises(ValueError, match="no alignment task set for the pair cartpole → door"):
        alignment_set("cartpole", "door")


def test_bad_demonstrations_and_a_foreign_checkpoint(tmp_path, pc_set, pendulum_demos) -> None:
    model = GAMAPA("pendulum", "cartpole", pc_set, config=TINY, seed=0)
    cart = pc_set.tasks[0].learner_demos
    with pytest.raises(ValueError, match="demonstrations have obs"):
        model.fit_policy(cart, 1)  # learner-domain demos as the expert domain's
    BC("pendulum", pendulum_demos, seed=0).save(tmp_path / "bc.pt")
    with pytest.raises(ValueError, match="is a BC checkpoint, not a GAMA-PA one"):
        GAMAPA.load(tmp_path / "bc.pt")
    with pytest.raises(ValueError, match="adv_weight must be >= 0"):
        GAMAConfig(adv_weight=-1.0)
