"""BC on the agents' policy network: a fit that lowers the loss and solves Pendulum from
controller demonstrations, sequential and joint use, Discrete actions, save / load, errors."""

from __future__ import annotations

import itertools
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "agents"))
from controllers import collect

from dtail.agents import GAIL
from dtail.baselines import BC, BCConfig
from dtail.eval import evaluate


@pytest.fixture(scope="module")
def demos():
    return {
        "pendulum": collect("pendulum", 10, 0),
        "cartpole-continuous": collect("cartpole-continuous", 3, 100),
        "cartpole": collect("cartpole", 3, 0),
    }


def test_fit_lowers_the_loss_and_imitates(demos) -> None:
    bc = BC("pendulum", demos["pendulum"], seed=0)
    before = bc.loss()
    bc.train(100)
    assert bc.loss() < 0.25 * before
    assert len(bc.losses) == 100 and bc.epochs == [100]
    assert bc.policy.embedding[-1].out_features == 64  # the agents' network shape
    res = evaluate(bc, "pendulum", n_episodes=5, seed=0)
    assert res.success_rate >= 0.8


def test_sequential_finetuning_and_joint_training(demos) -> None:
    seq = BC("pendulum", demos["pendulum"], seed=0).train(20)
    src_loss = seq.loss(0)
    seq.finetune("cartpole-continuous", demos["cartpole-continuous"], epochs=20)
    assert seq.epochs == [20, 20]
    assert seq.loss(0) > src_loss  # BC's own forgetting: one network, fitted to the target
    joint = BC("pendulum", demos["pendulum"], seed=0, config={"task_heads": True})
    joint.add_task("cartpole-continuous", demos["cartpole-continuous"])
    joint.train(20)
    assert set(joint.losses[-1]) == {"pendulum", "cartpole-continuous"}
    assert joint.loss(0) < src_loss * 3 and joint.loss(1) < joint.losses[0]["cartpole-continuous"]
    a, _ = joint.predict(np.zeros(4), task="cartpole-continuous")
    assert a.shape == (1,)


def test_linear_lr_schedule_decays_to_zero_within_each_call(demos) -> None:
    lin = BC("pendulum", demos["pendulum"], seed=0, config={"lr_schedule": "linear"})
    seen: list[float] = []
    step = lin.optimizer.step

    def record(*args, **kwargs):
        seen.append(lin.optimizer.param_groups[0]["lr"])
        return step(*args, **kwargs)

    lin.optimizer.step = record
    lin.train(4)
    n = len(seen)
    assert seen[0] == pytest.approx(1e-3) and 0 < seen[-1] < 1e-3 / (n - 1) * 1.01
    assert all(a > b for a, b in itertools.pairwise(seen))  # strictly decaying
    lin.train(2)  # a second call starts again from `lr`
    assert seen[n] == pytest.approx(1e-3)
    const = BC("pendulum", demos["pendulum"], seed=0).train(4)
    assert const.optimizer.param_groups[0]["lr"] == pytest.approx(1e-3)
    # the schedule changes the fit, not just a setting
    lin4 = BC("pendulum", demos["pendulum"], seed=0, config={"lr_schedule": "linear"}).train(4)
    assert lin4.loss() != const.loss()


def test_discrete_bc(demos) -> None:
    bc = BC("cartpole", demos["cartpole"], seed=0)
    before = bc.loss()
    bc.train(20)
    assert bc.loss() < before
    a, _ = bc.predict(np.zeros(4))
    assert a in (0, 1)


def test_save_load_round_trip(demos, tmp_path) -> None:
    bc = BC("pendulum", demos["pendulum"], seed=1).train(3)
    bc.finetune("cartpole-continuous", demos["cartpole-continuous"], epochs=2)
    bc.save(tmp_path / "bc.pt")
    loaded = BC.load(tmp_path / "bc.pt")
    obs = np.random.default_rng(0).standard_normal((5, 4)).astype(np.float32)
    np.testing.assert_array_equal(loaded.predict(obs, task=1)[0], bc.predict(obs, task=1)[0])
    assert loaded.epochs == [3, 2]
    bc.train(2)
    loaded.train(2)
    for x, y in zip(bc.policy.parameters(), loaded.policy.parameters(), strict=True):
        assert torch.equal(x, y)


def test_bad_input(demos, tmp_path) -> None:
    with pytest.raises(ValueError, match=r"obs \(T\+1, 4\).*obs \(T\+1, 3\)"):
        BC("pendulum", demos["cartpole-continuous"], seed=0)
    bc = BC("cartpole", demos["cartpole"], seed=0)
    with pytest.raises(ValueError, match="Box actions but 'cartpole' has Discrete"):
        bc.finetune("pendulum", demos["pendulum"], epochs=1)
    with pytest.raises(ValueError, match="epochs"):
        bc.train(0)
    with pytest.raises(ValueError, match="lr_schedule must be constant or linear"):
        BCConfig(lr_schedule="cosine")
    with pytest.raises(ValueError, match="unknown BC config keys"):
        BCConfig.from_dict({"epochs": 3})
    with pytest.raises(ValueError, match="already known"):
        bc.add_task("cartpole", demos["cartpole"])
    g = GAIL("cartpole", demos["cartpole"], seed=0, verbose=0)
    g.save(tmp_path / "g.pt")
    with pytest.raises(ValueError, match="GAIL checkpoint, not a BC one"):
        BC.load(tmp_path / "g.pt")
