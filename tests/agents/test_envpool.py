"""Env pools: worker processes step the same envs as this process does, bit for bit, and
roll out the same rollouts; `env_workers` in the agents' config; failures named."""

from __future__ import annotations

import functools
import multiprocessing
from pathlib import Path

import numpy as np
import pytest
import torch
from benchmark_scripts import BENCHMARKS, load_script, run_main
from controllers import collect

import dtail
from dtail.agents import GAIL, GAILConfig
from dtail.agents.core.envpool import ProcessEnvPool, SerialEnvPool, make_env_pool
from dtail.agents.core.rollout import collect_rollout
from dtail.agents.core.tasks import TaskRef

TINY = dict(n_envs=3, n_steps=64, n_epochs=2, batch_size=64, disc_batch_size=64, eval_every=0)


def _run(pool, n: int, steps: int, seed: int) -> list:
    """`steps` steps of random actions; everything the pool returns."""
    rng = np.random.default_rng(seed)
    out = [pool.reset([100 + i for i in range(n)])]
    for _ in range(steps):
        s = pool.step([rng.uniform(-2, 2, size=1).astype(np.float32) for _ in range(n)])
        out.append((s.obs, s.rewards, s.terminated, s.truncated, s.successes, s.final_obs))
    return out


def _equal(a, b) -> None:
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            _equal(a[k], b[k])
    elif isinstance(a, tuple | list):
        assert len(a) == len(b)
        for x, y in zip(a, b, strict=True):
            _equal(x, y)
    else:
        np.testing.assert_array_equal(a, b)


def test_workers_step_the_same_envs_bit_for_bit() -> None:
    # Pendulum truncates at 200 steps: resets, final observations, 3 envs on 2 workers
    factory = functools.partial(TaskRef("pendulum").make, seed=None)
    serial = make_env_pool(factory, 3, workers=0)
    procs = make_env_pool(factory, 3, workers=2, name="pendulum")
    assert isinstance(serial, SerialEnvPool) and isinstance(procs, ProcessEnvPool)
    try:
        a, b = _run(serial, 3, 450, 0), _run(procs, 3, 450, 0)
    finally:
        serial.close()
        procs.close()
    _equal(a, b)
    truncated = [step[3] for step in a[1:]]
    assert np.array_equal(np.flatnonzero([t.any() for t in truncated]), [199, 399])
    assert sorted(a[200][5]) == [0, 1, 2]  # the truncated episodes' last observations
    assert not procs._procs  # closed


def test_rollouts_in_workers_equal_the_serial_one() -> None:
    # Pendulum truncates at 200 of the 210 steps: episode endings and truncated values in
    # every chunk (3 envs: chunks of 1 on 2 workers)
    agent = GAIL("pendulum", collect("pendulum", 2, 0), config=TINY, seed=0, verbose=0)
    n_steps = 210
    actor = agent._actor(0, agent.policy)
    noise = agent.policy.noise(np.random.default_rng(1), (n_steps, 3))
    factory = functools.partial(TaskRef("pendulum").make, seed=None)
    rollouts = []
    for workers in (0, 2):
        pool = make_env_pool(factory, 3, workers=workers, name="pendulum")
        try:
            rollouts.append(
                collect_rollout(pool, actor, reset_seeds=[7, 8, 9], n_steps=n_steps, noise=noise)
            )
        finally:
            pool.close()
    serial, procs = rollouts
    _equal(vars(serial), vars(procs))
    assert len(serial.episode_returns) == 3 and serial.truncated_value[199].all()
    assert serial.actions.shape == (n_steps, 3, 1)
    with pytest.raises(ValueError, match="expected 3 reset seeds and noise of shape"):
        collect_rollout(pool, actor, reset_seeds=[7, 8], n_steps=n_steps, noise=noise)


def _echo(envs, x):
    return x, len(envs)


def _fails_in_a_worker(envs, x):
    if multiprocessing.parent_process() is not None:
        raise RuntimeError(f"chunk {x} failed")
    return x


def test_agent_trains_the_same_with_env_workers() -> None:
    demos = collect("cartpole", 3, 0)
    params = []
    for workers in (0, 2):
        agent = GAIL("cartpole", demos, config={**TINY, "env_workers": workers}, seed=0, verbose=0)
        try:
            stats = [agent._iterate(0, "train") for _ in range(3)]
        finally:
            agent.close()
        assert agent._envs == {}
        params.append((agent.policy.state_dict(), stats))
    (p0, s0), (p1, s1) = params
    for k in p0:
        torch.testing.assert_close(p0[k], p1[k], rtol=0, atol=0)
    assert s0 == s1 and "rollout/true_return" in s0[-1]  # episodes ended in the rollouts


def _broken_in_a_worker():
    if multiprocessing.parent_process() is not None:
        raise RuntimeError("no such robot")
    return TaskRef("pendulum").make(seed=None)


def test_failures_are_named() -> None:
    with pytest.raises(ValueError, match="env_workers must be below n_envs"):
        GAILConfig.from_dict({"n_envs": 2, "env_workers": 2})
    with pytest.raises(ValueError, match="env_workers"):
        GAILConfig.from_dict({"env_workers": -1})
    with pytest.raises(RuntimeError, match=r"(?s)an env worker of 'robot' failed.*no such robot"):
        ProcessEnvPool(_broken_in_a_worker, 3, workers=2, name="robot")
    with pytest.raises(ValueError, match="cannot be pickled"):
        ProcessEnvPool(lambda: None, 2, workers=1, name="lambda")
    pool = ProcessEnvPool(functools.partial(TaskRef("pendulum").make, seed=None), 2, workers=1)
    try:
        with pytest.raises(ValueError, match="expected 2 values"):
            pool.reset([1, 2, 3])
        with pytest.raises(ValueError, match=r"expected 2 argument tuples \(one per chunk\)"):
            pool.run(_fails_in_a_worker, [(0,)])
        assert pool.run(_echo, [(0,), (1,)]) == [(0, 1), (1, 1)]  # one env per chunk
        with pytest.raises(RuntimeError, match=r"(?s)worker 1:.*chunk 1 failed"):
            pool.run(_fails_in_a_worker, [(0,), (1,)])
    finally:
        pool.close()


def test_compare_checkouts_measures_both_sides(tmp_path, capsys) -> None:
    # a checkout against itself, on a tiny budget: every rate and both ratios printed. The
    # checkout is this one's scripts with the dtail that is installed (its extension built)
    checkout = tmp_path / "checkout"
    checkout.mkdir()
    for name, target in (
        ("benchmarks", BENCHMARKS),
        ("tests", BENCHMARKS.parent / "tests"),
        ("dtail", Path(dtail.__file__).parent),
    ):
        (checkout / name).symlink_to(target)
    mod = load_script("compare_checkouts")
    root = str(checkout)
    run_main(mod, root, root, "--task", "pendulum", "--steps", "1600", "--repeats", "1")
    out = capsys.readouterr().out
    lines = [line.split() for line in out.splitlines() if line.startswith("repeat 1:")]
    assert len(lines) == 3 and "after / before:" in out
    rates = [float(words[-5].replace(",", "")) for words in lines]
    assert all(r > 100 for r in rates)  # env steps per second, each side really ran
    with pytest.raises(SystemExit, match="is not a dtail checkout"):
        run_main(mod, str(tmp_path), root)
    bare = tmp_path / "bare"  # a checkout whose extension was never built
    (bare / "dtail").mkdir(parents=True)
    (bare / "benchmarks").symlink_to(BENCHMARKS)
    with pytest.raises(SystemExit, match="has no built Rust extension"):
        run_main(mod, str(bare), root)
