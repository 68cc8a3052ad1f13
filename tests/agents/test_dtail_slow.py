"""Slow: DTAIL-GAN with the Pendulum → CartPole experiment's agent settings learns the
source, adapts, and then performs both tasks (`pytest -m slow`, a few minutes on 2 cores)."""

from __future__ import annotations

import pytest
import torch
from controllers import collect
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from dtail.adaptation import Bernoulli
from dtail.agents import DTAILGAN, DTAILGANConfig
from dtail.cli import config_dir
from dtail.eval import curve_base_seed, evaluate


@pytest.mark.slow
def test_pendulum_to_cartpole_reaches_target_success_and_keeps_the_source() -> None:
    torch.set_num_threads(1)
    with initialize_config_dir(config_dir=str(config_dir()), version_base=None):
        cfg = compose("config", overrides=["experiment=dtail_pendulum_cartpole"])
    agent_cfg = DTAILGANConfig.from_dict(OmegaConf.to_container(cfg.agent, resolve=True))
    agent = DTAILGAN("pendulum", collect("pendulum", 30, 0), config=agent_cfg, seed=0, verbose=0)
    agent.train(240_000)
    seed = curve_base_seed(0)  # held-out seeds, not the final evaluation's
    assert evaluate(agent, "pendulum", n_episodes=20, seed=seed, task=0).success_rate >= 0.9
    agent.adapt(
        "cartpole-continuous",
        collect("cartpole-continuous", 15, 100),
        schedule=Bernoulli(0.1, seed=0),
        total_timesteps=240_000,
    )
    target = evaluate(agent, "cartpole-continuous", n_episodes=20, seed=seed, task=1)
    source = evaluate(agent, "pendulum", n_episodes=20, seed=seed, task=0)
    assert target.success_rate >= 0.9, target
    assert source.success_rate >= 0.8, source
