# @package _global_
# Chapter 3, domain adaptation Pendulum → CartPole (Discrete(2)): Table 3.3, second column.
#   dtail experiment=dail_pendulum_cartpole seed=0
defaults:
  - dail_pendulum_acrobot
  - _self_

experiment_name: dail_pendulum_cartpole
expert_domain: {name: pendulum, physics: null}
learner_domain: {name: cartpole, physics: null}
demos:
  expert: {kind: ppo, total_timesteps: null}   # TRPO: 96 % on pendulum here, PPO 100 %
# CartPole's episodes end by falling: the preset's DAC counts and λ = 1 (the parent,
# dail_pendulum_acrobot, holds Acrobot's endings with λ 0.1)
dail_agent: {absorbing_value: counts, lam: 1.0}
