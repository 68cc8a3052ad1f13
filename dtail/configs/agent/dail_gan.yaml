# DAIL-GAN, our settings (dtail.agents.DAILGANConfig; docs/agents.md "DAIL-GAN"): thesis
# Table 3.2 sizes, TRPO for π_L, λ = 1, pairing by normalized time t/H, zero-padded inputs
# of F, the reward normalized by its running return std (as GAIL), and absorbing states
# (DAC): a terminal step earns the absorbing state's reward forever, so the reward's sign
# no longer decides whether ending an episode pays. Measured (docs/agents.md, seed 0, 200k
# steps): Pendulum → CartPole 500 with absorbing states against 8.8 for the untrained-D
# control (without them both reach 500: softplus(ℓ) > 0 pays for surviving).
defaults:
  - dail_gan_schema
  - _self_

learner: trpo
lam: 1.0
pairing: normalized
inputs: pad
size: low
normalize_reward: true
reward_kind: gail
absorbing: true
