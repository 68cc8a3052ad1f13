# GAMA-PA (dtail.baselines.GAMAPA, GAMAConfig): generative adversarial MDP alignment on an
# alignment task set (dtail.baselines.alignment_tasks), then zero-shot policy adaptation.
# The experiments' `gama_agent` node holds overrides of these settings (null: these).
# Measurements: docs/baselines.md, "GAMA-PA".
state_map_hidden: [64, 64]   # f: S_y -> S_x
action_map_hidden: [32]      # g: A_x -> A_y
hidden: [64, 64]             # the x policies, the dynamics models, the discriminator
map_lr: 1.0e-3
model_lr: 1.0e-3
disc_lr: 1.0e-3
policy_lr: 1.0e-3
batch_size: 128              # transitions per task and domain per alignment iteration
policy_batch_size: 256
bc_weight: 1.0               # BC through the maps in y
adv_weight: 0.1              # adversarial MDP alignment (one discriminator per task)
dyn_weight: 1.0              # dynamics consistency P_x(f(s), pi_x(f(s))) = f(P_y(s, g(.)))
disc_updates: 1
residual_maps: false         # same-space pairs only: f, g = identity + an MLP starting at 0
n_align_demos: 10            # scripted demonstrations per alignment task and domain
obs_norm_epsilon: 1.0e-4
obs_clip: 10.0
