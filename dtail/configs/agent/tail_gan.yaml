# TAIL-GAN, our settings (dtail.agents.TAILGANConfig; docs/agents.md "TAIL-GAN"): the
# feature alignment of DAIL-GAN between the source task (30 demonstrations) and the target
# task the policy acts in, plus a target discriminator D_T on the 15 target demonstrations
# (target rollouts negative); reward (1 − β)·softplus(ℓ_align) + β·softplus(ℓ_T), β =
# target_weight. Thesis Table 3.2 sizes, TRPO, λ = 1, pairing by normalized time t/H.
# Absorbing states (DAC), as agent=dail_gan: a terminal step earns the absorbing state's
# reward forever. Measured (docs/agents.md, seed 0, 200k steps): Pendulum → CartPole 98 %
# against 0 % for the untrained-D control (without them both reach 100 %: survival pays).
defaults:
  - tail_gan_schema
  - _self_

learner: trpo
lam: 1.0
target_weight: 0.5
pairing: normalized
inputs: pad
size: low
normalize_reward: true
reward_kind: gail
absorbing: true
