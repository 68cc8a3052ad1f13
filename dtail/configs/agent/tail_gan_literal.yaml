# TAIL-GAN as the thesis's Algorithm 3 reads (the "TAIL-GAN (literal)" row): the source-
# likeness reward softplus(ℓ(F(s_T, a_T))) alone — the 15 target demonstrations are not used
# by the learner (no target discriminator, target_weight 0). Where the thesis is silent the
# literal reading stands, as agent=dail_gan_thesis: pairing by the step index t ("cut"
# where the horizons differ), zero-padded inputs, λ = 1, no reward normalization, no R1.
defaults:
  - tail_gan_schema
  - _self_

learner: trpo
lr: 3.0e-4
disc_lr: 3.0e-4
size: low
lam: 1.0
target_weight: 0.0
pairing: cut
inputs: pad
normalize_reward: false
disc_grad_penalty: 0.0
reward_kind: gail
absorbing: false           # an ending is worth 0 (the thesis; docs/agents.md "Absorbing states")
