# @package _global_
# Chapter 5, Door → Hammer (Adroit). Needs demonstrations: a local Minari/D4RL human
# dataset (kind: minari, path: D4RL/door/human-v2) or MPC-expert collections
# (`dtail experiment=collect env=door expert=mpc n_demos=30`, then kind: file, path: ...).
defaults:
  - dtail_pendulum_cartpole
  - _self_

experiment_name: dtail_door_hammer
source: {name: door, physics: null}
target: {name: hammer, physics: null}
demos:
  source_expert: {kind: minari, path: null}
  target_expert: {kind: minari, path: null}
budget:
  source_timesteps: 1000000
  adapt_timesteps: 500000
  ppo_source_timesteps: 1000000
  ppo_target_timesteps: 500000
methods: ["PPO", "DTAIL-GAN", "DTAIL-GAN (thesis)", "DTAIL-GAN + fine-tuning",
          "GAIL + fine-tuning", "BC", "BC + fine-tuning", "BC (joint)", "PPO + fine-tuning"]
task_settings:
  gamma: 0.99
  target_gamma: 0.99
