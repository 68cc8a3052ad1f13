# DAIL-GAN with the thesis's settings (shared/DESIGN.md §4.2), the "DAIL-GAN (thesis)" row.
# Where the thesis is silent the literal reading stands: pairing by the step index t
# ("cut" where the horizons differ), zero-padded inputs, λ = 1, no reward normalization,
# no R1 penalty.
defaults:
  - dail_gan_schema
  - _self_

learner: trpo              # "policy gradient" (TRPO, GAIL's optimizer)
lr: 3.0e-4                 # Adam 3e-4 (the critic's; TRPO moves the actor)
disc_lr: 3.0e-4            # Adam 3e-4 for F, G and D
size: low                  # Table 3.2 low-dim: F 32-32 → 16, G 32-32, D 32-32
lam: 1.0
pairing: cut               # s_E^t and s_L^t: the same step index
inputs: pad
normalize_reward: false
disc_grad_penalty: 0.0
reward_kind: gail          # softplus(ℓ) = −log(1 − D) (the printed −log D(F(s_E, a_E)) is a typo)
absorbing: false            # an ending is worth 0 (the thesis; docs/agents.md "Absorbing states")
