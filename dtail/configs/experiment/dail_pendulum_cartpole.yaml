# @package _global_
# Chapter 3, domain adaptation Pendulum → CartPole (Discrete(2)): Table 3.3, second column.
#   dtail experiment=dail_pendulum_cartpole seed=0
defaults:
  - /protocol/domain_adaptation
  - _self_

experiment_name: dail_pendulum_cartpole
expert_domain: {name: pendulum, physics: null}
learner_domain: {name: cartpole, physics: null}
demos:
  expert: {kind: ppo, total_timesteps: null}   # TRPO: 96 % on pendulum here, PPO 100 %
# DAIL-GAN: the preset (DAC counts, λ 1): CartPole's episodes end by falling
