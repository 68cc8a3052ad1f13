# @package _global_
# Chapter 3, domain adaptation Acrobot → CartPole (Discrete(2)): Table 3.3, third column.
#   dtail experiment=dail_acrobot_cartpole seed=0
defaults:
  - dail_pendulum_acrobot
  - _self_

experiment_name: dail_acrobot_cartpole
expert_domain: {name: acrobot, physics: null}
learner_domain: {name: cartpole, physics: null}
demos:
  expert: {kind: trpo, total_timesteps: null}  # the thesis's TRPO expert: 100 % on acrobot here
# CartPole's episodes end by falling: the preset's DAC counts and λ = 1 (the parent,
# dail_pendulum_acrobot, holds Acrobot's endings with λ 0.1)
dail_agent: {absorbing_value: counts, lam: 1.0}
