# @package _global_
# Chapter 3, domain adaptation Acrobot → CartPole (Discrete(2)): Table 3.3, third column.
#   dtail experiment=dail_acrobot_cartpole seed=0
defaults:
  - /protocol/domain_adaptation
  - _self_

experiment_name: dail_acrobot_cartpole
expert_domain: {name: acrobot, physics: null}
learner_domain: {name: cartpole, physics: null}
demos:
  expert: {kind: trpo, total_timesteps: null}  # the thesis's TRPO expert: 100 % on acrobot here
# DAIL-GAN: the preset (DAC counts, λ 1): CartPole's episodes end by falling
