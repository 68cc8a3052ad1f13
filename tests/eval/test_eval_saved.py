"""`python -m dtail.eval.saved`: a checkpoint evaluated on its own tasks and seeds gives what
evaluating the agent directly gives; its kind is read from the header; bad input is named."""

from __future__ import annotations

import json
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "agents"))
from controllers import collect

from dtail.agents import DAILGAN, TAILGAN
from dtail.agents.core.checkpoint import checkpoint_format, write_checkpoint
from dtail.baselines import BC, NFQI, NFQITATL
from dtail.eval import evaluate
from dtail.eval.saved import EvalTarget, eval_targets, evaluate_saved, main

S, T = "pendulum", "cartpole-continuous"
TINY = dict(n_envs=2, n_steps=64, batch_size=64, disc_batch_size=64, eval_every=0)


@pytest.fixture(scope="module")
def tail(tmp_path_factory) -> Path:
    agent = TAILGAN(S, collect(S, 2, 0), T, collect(T, 2, 0), config=TINY, seed=7, verbose=0)
    agent.train(256)
    path = agent.save(tmp_path_factory.mktemp("tail") / "tail.pt")
    agent.close()
    return path


@pytest.fixture(scope="module")
def two_task_bc(tmp_path_factory) -> Path:
    bc = BC(S, collect(S, 1, 0), seed=0)
    bc.add_task(T, collect(T, 1, 0))
    return bc.train(1).save(tmp_path_factory.mktemp("bc") / "bc.pt")


def _returns(result) -> list[float]:
    return [float(r) for r in result.returns]


def test_each_task_on_the_training_seed_as_a_direct_evaluation(tail) -> None:
    """By default a TAIL-GAN is evaluated on its target (its policy never acts in the
    source); `task=` picks either."""
    assert checkpoint_format(tail) == "dtail.TAILGAN"
    assert [t for t, _ in evaluate_saved(tail, n_episodes=1)] == [EvalTarget(T, None, 1)]
    got = evaluate_saved(tail, task=0, n_episodes=3) + evaluate_saved(tail, task=1, n_episodes=3)
    assert [t for t, _ in got] == [EvalTarget(S, None, 0), EvalTarget(T, None, 1)]
    agent = TAILGAN.load(tail, verbose=0)
    for target, result in got:
        direct = evaluate(agent, target.env, n_episodes=3, seed=7, task=target.task)
        assert _returns(result) == _returns(direct)
    other_seed = evaluate(agent, T, n_episodes=3, seed=8, task=1)
    agent.close()
    ((_, seeded),) = evaluate_saved(tail, task=1, n_episodes=3, seed=8)
    assert _returns(seeded) == _returns(other_seed)
    ((_, sampled),) = evaluate_saved(tail, task=0, n_episodes=3, deterministic=False)
    assert _returns(sampled) != _returns(got[0][1])  # σ > 0: sampled actions differ


def test_another_env_or_physics_for_one_chosen_task(tail, two_task_bc) -> None:
    ((target, result),) = evaluate_saved(tail, task=1, env=T, n_episodes=2)
    ((_, plain),) = evaluate_saved(tail, task=1, n_episodes=2)
    assert target == EvalTarget(T, None, 1) and _returns(result) == _returns(plain)
    # the physics reach make_env, which refuses overrides for a non-MuJoCo env by name
    with pytest.raises(ValueError, match="MuJoCo envs only; 'pendulum'"):
        evaluate_saved(tail, task=0, physics={"body_mass": {"pole": 2.0}}, n_episodes=2)
    with pytest.raises(ValueError, match="choose one with task="):
        evaluate_saved(two_task_bc, env=S)  # BC acts in both its tasks
    with pytest.raises(ValueError, match=r"task 2: .* 0 \(pendulum\), 1 \(cartpole-continuous\)"):
        evaluate_saved(tail, task=2)


def test_each_kind_acts_in_its_own_tasks(two_task_bc) -> None:
    """DAIL-GAN: its learner domain only; BC: its task set; NFQI + TA-TL: the target task."""
    dail = DAILGAN(S, collect(S, 1, 0), "cartpole", config=TINY, seed=0, verbose=0)
    assert eval_targets(dail) == [EvalTarget("cartpole", None, 0)]
    dail.close()
    assert eval_targets(BC(T, collect(T, 1, 0), seed=0)) == [EvalTarget(T, None, 0)]
    assert [t for t, _ in evaluate_saved(two_task_bc, n_episodes=1)] == [
        EvalTarget(S, None, 0),
        EvalTarget(T, None, 1),
    ]
    assert eval_targets(NFQITATL(S, "cartpole", seed=0)) == [EvalTarget("cartpole", None, None)]


def test_a_single_task_baseline_and_the_cli(tmp_path, capsys) -> None:
    model = NFQI("cartpole", config={"q_hidden": [8], "max_updates": 2}, seed=3)
    assert eval_targets(model) == [EvalTarget("cartpole", None, None)]
    model.train(1)
    path = model.save(tmp_path / "nfqi.pt")
    main([str(path), "--episodes", "2", "--json"])
    (row,) = json.loads(capsys.readouterr().out)
    assert row["env"] == "cartpole" and row["task"] is None and row["n_episodes"] == 2
    direct = evaluate(model, "cartpole", n_episodes=2, seed=3)
    assert np.allclose(row["returns"], direct.returns)
    main([str(path), "--episodes", "2", "--sampled"])
    assert "cartpole: success" in capsys.readouterr().out


def test_files_that_are_not_evaluable_checkpoints_are_named(tmp_path) -> None:
    with pytest.raises(FileNotFoundError):
        evaluate_saved(tmp_path / "missing.pt")
    text = tmp_path / "notes.txt"
    text.write_text("hello")
    with pytest.raises(ValueError, match="no dtail checkpoint header"):
        evaluate_saved(text)
    sb3 = tmp_path / "expert.zip"
    with zipfile.ZipFile(sb3, "w") as z:
        z.writestr("data", "{}")
    with pytest.raises(ValueError, match="SB3 model"):
        checkpoint_format(sb3)
    other = write_checkpoint(tmp_path / "x.pt", {"format": "dtail.Other", "format_version": 1})
    with pytest.raises(ValueError, match=r"'dtail\.Other' checkpoint; this tool evaluates"):
        evaluate_saved(other)
    with pytest.raises(SystemExit, match=r"dtail\.eval\.saved: .*no dtail checkpoint header"):
        main([str(text)])
