# DTAIL-GAN with the thesis's settings (shared/DESIGN.md §4.1), the "DTAIL-GAN (thesis)" row.
# Where the thesis is silent the schema's defaults stand (PPO minibatches, discriminator
# size, R1 penalty, rollout length). Task-level settings (discounts, rollout length,
# evaluation) come from the experiment's `task_settings`.
defaults:
  - dtail_gan_schema
  - _self_

lr: 1.0e-4                 # "Adam, lr 1e-4"
disc_lr: 1.0e-4
embedding_dim: 64          # z ∈ R^64
disc_input: action         # D sees the action alone
agent_pairs: both          # D's negatives: rollout (s, a) and generated (ŝ, G(E(ŝ)))
contrastive_weight: 1.0    # the losses are summed, unweighted
gen_adv_weight: 1.0        # the generator's adversarial loss BCE(ℓ(ŝ, G(E(ŝ))), 1)
sigma_aug: 1.0             # ε ~ N(0, 1) in raw state units
sigma_aug_in_demo_std: false
bc_weight: 0.0             # no BC term, no BC anchor, no distillation, one generator
ppo_bc_weight: 0.0
distill_weight: 0.0
task_heads: false
selection: final           # the policy at the end of each phase (no oracle)
