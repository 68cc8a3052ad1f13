# @package _global_
# A small end-to-end run on CPU (expert → demos → source training → adaptation →
# evaluation → table) in well under 15 minutes on 2 cores:
#   dtail experiment=quickstart
defaults:
  - dtail_pendulum_cartpole
  - _self_

experiment_name: quickstart
budget:
  source_timesteps: 160000
  adapt_timesteps: 80000
methods: ["PPO", "DTAIL-GAN"]
eval:
  episodes: 30
