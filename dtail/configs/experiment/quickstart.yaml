# @package _global_
# A small end-to-end run on CPU (expert → demos → source training → adaptation →
# evaluation → table) in well under 15 minutes on 2 cores:
#   dtail experiment=quickstart
defaults:
  - dtail_pendulum_cartpole
  - _self_

experiment_name: quickstart
table_experiment: dtail_pendulum_cartpole   # the thesis-table column its numbers go in
budget:
  source_timesteps: 240000
  adapt_timesteps: 240000
methods: ["PPO", "DTAIL-GAN"]
eval:
  episodes: 30
