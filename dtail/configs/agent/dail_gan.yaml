# DAIL-GAN, our settings (dtail.agents.DAILGANConfig; docs/agents.md "DAIL-GAN"): thesis
# Table 3.2 sizes, TRPO for π_L, λ = 1, pairing by normalized time t/H, zero-padded inputs
# of F, the reward normalized by its running return std (as GAIL). Not tuned yet: on
# Pendulum → CartPole every variant measured reached 500, and so did an untrained D
# (docs/agents.md); the λ sweep {0.1, 1, 10} is the experiment layer's.
defaults:
  - dail_gan_schema
  - _self_

learner: trpo
lam: 1.0
pairing: normalized
inputs: pad
size: low
normalize_reward: true
