# NFQI + TA-TL baseline (dtail.baselines.NFQITATL, Table 4.3): NFQI on the source task's true
# reward, an unpaired inter-task state mapping and dynamics models, then NFQI on the target
# task's true reward exploring with the target apprentice. Keys: dtail.baselines.TATLConfig;
# `source` / `target`: dtail.baselines.NFQIConfig overrides of each task's NFQI. An
# experiment's `nfqi_tatl` node is merged over this file (null: this file as it is).
# Budgets (NFQI iterations) are the experiment's budget.nfqi_source_iterations /
# budget.nfqi_target_iterations. Measurements: docs/baselines.md.
source:
  # Pendulum: γ 0.98 and rewards × 0.1 (Q in [-80, 0]); 5 torque levels in [-2, 2]; 100 %
  # success after ~20 iterations (docs/baselines.md)
  gamma: 0.98
  reward_scale: 0.1
  action_levels: 5
target:
  # CartPole (continuous): the two pushes ±1 (CartPole's own discrete action set); NFQI's
  # defaults otherwise (γ 0.97, 50 epochs capped at 500 minibatch steps per iteration). The
  # policy reported: the Q whose own (ε = 0.05, unguided) training episodes scored best —
  # NFQI's greedy policy oscillates on CartPole (the last Q scored 0 % / 205 in one run)
  action_levels: 2
  selection: best_return
mapping_episodes: 20       # random episodes of each task for the alignment and the models
mapping_steps: 600
mapping_lr: 0.01
mapping_batch: 128
mapping_restarts: 4
mapping_hidden: []         # linear χ and ψ
mapping_method: mmd        # ours; uma: the paper's manifold alignment (uma_points, uma_neighbours, uma_mu)
cycle_weight: 1.0
model_hidden: [64, 64]
model_lr: 0.001
model_batch: 256
model_updates: 1000
model_refit_updates: 200
guide_start: 1.0           # the apprentice's share of the target exploration, decaying
guide_end: 0.0
guide_iterations: 20
