"""`config.device`: CPU stays the default and unchanged; "auto" falls back to the CPU; a
GPU asked for where there is none is a named error before any work; checkpoints move
between devices. The CUDA tests run only where torch finds a GPU."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from controllers import collect

from dtail.agents import DTAILGAN, GAIL
from dtail.agents.core.device import is_device_name, resolve_device
from dtail.baselines import BC

TINY = dict(n_envs=2, n_steps=32, n_epochs=2, batch_size=32, disc_batch_size=64, eval_every=0)
CUDA = torch.cuda.is_available()


@pytest.fixture(scope="module")
def demos():
    return {"pendulum": collect("pendulum", 3, 0), "cartpole": collect("cartpole", 3, 0)}


def _fingerprint(agent) -> list[np.ndarray]:
    obs = np.linspace(-1, 1, 12, dtype=np.float32).reshape(4, 3)
    params = [p.detach().cpu().numpy().copy() for p in agent.policy.parameters()]
    return [agent.predict(obs)[0], *params]


def test_explicit_cpu_is_bit_identical_to_the_default(demos) -> None:
    runs = []
    for extra in ({}, {"device": "cpu"}, {"device": "auto"} if not CUDA else {"device": "cpu"}):
        agent = DTAILGAN("pendulum", demos["pendulum"], config={**TINY, **extra}, seed=3, verbose=0)
        agent.train(128)
        runs.append(_fingerprint(agent))
        agent.close()
    for other in runs[1:]:
        assert all(np.array_equal(a, b) for a, b in zip(runs[0], other, strict=True))


def test_device_names() -> None:
    assert all(is_device_name(n) for n in ("cpu", "auto", "cuda", "cuda:1"))
    assert not any(is_device_name(n) for n in ("tpu", "cuda:x", "", None, 0, "CPU"))
    assert resolve_device("auto").type == ("cuda" if CUDA else "cpu")


@pytest.mark.parametrize("bad", ["tpu", "cuda:x", 3])
def test_unknown_device_is_refused_by_the_configs(demos, bad) -> None:
    with pytest.raises(ValueError, match="device"):
        GAIL("pendulum", demos["pendulum"], config={**TINY, "device": bad}, seed=0, verbose=0)
    with pytest.raises(ValueError, match="device"):
        BC("pendulum", demos["pendulum"], config={"device": bad}, seed=0)


@pytest.mark.skipif(CUDA, reason="this machine has a GPU")
def test_cuda_without_a_gpu_is_a_named_error_before_work(demos) -> None:
    for make in (
        lambda: DTAILGAN("pendulum", demos["pendulum"], config={"device": "cuda"}, seed=0),
        lambda: GAIL("pendulum", demos["pendulum"], config={"device": "cuda:0"}, seed=0),
        lambda: BC("pendulum", demos["pendulum"], config={"device": "cuda"}, seed=0),
    ):
        with pytest.raises(ValueError, match=r"device='cuda(:0)?'.*no CUDA GPU"):
            make()


def test_load_takes_a_device_over_the_saved_one(demos, tmp_path) -> None:
    agent = GAIL("pendulum", demos["pendulum"], config=TINY, seed=0, verbose=0)
    agent.train(64)
    agent.save(tmp_path / "g.pt")
    before = _fingerprint(agent)
    again = GAIL.load(tmp_path / "g.pt", device="auto", verbose=0)
    assert again.device == resolve_device("auto")
    # a config that differs only in its device is the same configuration
    same = GAIL.load(tmp_path / "g.pt", config={**TINY, "device": "auto"}, verbose=0)
    for loaded in (again, same):
        assert all(
            np.allclose(a, b, atol=1e-6) for a, b in zip(before, _fingerprint(loaded), strict=True)
        )
    bc = BC("pendulum", demos["pendulum"], seed=0).train(2)
    bc.save(tmp_path / "bc.pt")
    assert BC.load(tmp_path / "bc.pt", device="auto").device == resolve_device("auto")


@pytest.mark.skipif(not CUDA, reason="needs a CUDA GPU")
@pytest.mark.parametrize("task", ["pendulum", "cartpole"])
def test_agents_train_on_cuda_and_load_on_the_cpu(demos, tmp_path, task) -> None:
    for cls in (DTAILGAN, GAIL):
        if cls is DTAILGAN and task == "cartpole":
            continue  # DTAIL-GAN's tasks are Box-action tasks
        agent = cls(task, demos[task], config={**TINY, "device": "cuda"}, seed=0, verbose=0)
        assert next(agent.policy.parameters()).device.type == "cuda"
        agent.train(128)
        agent.save(tmp_path / "a.pt")
        cpu = cls.load(tmp_path / "a.pt", device="cpu", verbose=0)
        obs = np.zeros((2, demos[task][0].obs.shape[1]), np.float32)
        assert np.allclose(agent.predict(obs)[0], cpu.predict(obs)[0], atol=1e-5)
        cpu.train(64)  # and goes on training there
    bc = BC(task, demos[task], config={"device": "cuda"}, seed=0).train(3)
    assert bc.loss() < float("inf")
