# @package _global_
# Chapter 5, Door → Hammer (Adroit): thesis Tables 5.3–5.6, the Adroit column.
#   dtail experiment=dtail_door_hammer seed=0
# Demonstrations from the scripted experts (expert=adroit: the door phase controller, 95 %;
# the hammer reference replay, 100 %; docs/experts.md), collected on first use. A local
# Minari / D4RL human dataset works too: source_expert: {kind: minari, path: D4RL/door/human-v2}.
defaults:
  - dtail_pendulum_cartpole
  - /baseline/bc_adroit@bc   # BC: the Adroit settings
  - _self_

experiment_name: dtail_door_hammer
source: {name: door, physics: null}
target: {name: hammer, physics: null}
demos:
  source_expert: {kind: adroit}
  target_expert: {kind: adroit}
budget:                    # what 2 CPU cores allow (the thesis: far more; docs/results.md)
  source_timesteps: 300000
  adapt_timesteps: 300000
  ppo_source_timesteps: 300000
  ppo_target_timesteps: 300000
methods: ["PPO", "DTAIL-GAN", "DTAIL-GAN (thesis)", "DTAIL-GAN + fine-tuning",
          "GAIL + fine-tuning", "BC", "BC + fine-tuning", "BC (joint)", "PPO + fine-tuning"]
task_settings:
  gamma: 0.99
  target_gamma: 0.99
