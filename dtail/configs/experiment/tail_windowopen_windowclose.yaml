# @package _global_
# Chapter 4, task adaptation WindowOpen → WindowClose (Meta-World v3, scripted experts):
# Table 4.3, second column.
#   dtail experiment=tail_windowopen_windowclose seed=0
defaults:
  - tail_pendulum_cartpole
  - _self_

experiment_name: tail_windowopen_windowclose
source: {name: window-open, physics: null}
target: {name: window-close, physics: null}
demos:
  source_expert: {kind: scripted}
  target_expert: {kind: scripted}
budget:
  tail_timesteps: 600000
  ppo_source_timesteps: 300000   # as in dtail_windowopen_windowclose
  ppo_target_timesteps: 300000
