# @package _global_
# Chapter 5, Pendulum → CartPole (continuous): thesis Tables 5.3–5.6, first column.
#   dtail experiment=dtail_pendulum_cartpole seed=0
#   dtail -m experiment=dtail_pendulum_cartpole seed=0,1,2 hydra/launcher=joblib_local
defaults:
  - override /agent: dtail_gan
  - override /schedule: bernoulli

job: dtail
experiment_name: dtail_pendulum_cartpole
# A sweep point's label (null: none): its rows are "<method> [<variant>]" in result.json,
# results.md and the aggregate's tables, e.g. variant=2M with budget.source_timesteps=2000000
variant: null
source: {name: pendulum, physics: null}
target: {name: cartpole-continuous, physics: null}
demos:
  n_source: 30
  n_target: 15
  source_expert: {kind: ppo, total_timesteps: null}
  target_expert: {kind: ppo, total_timesteps: null}
  cache_dir: null          # default: $DTAIL_CACHE/demos or ~/.cache/dtail/demos
budget:
  source_timesteps: 400000 # DTAIL-GAN (both presets) and GAIL, source phase
  adapt_timesteps: 480000  # ... and adaptation / fine-tuning phase
  ppo_source_timesteps: 200000
  ppo_target_timesteps: 480000
# The rows of Tables 5.3–5.6 (dtail.eval.tables.METHODS); drop what you do not need.
methods: ["PPO", "DTAIL-GAN", "DTAIL-GAN (thesis)", "DTAIL-GAN + fine-tuning",
          "GAIL + fine-tuning", "BC", "BC + fine-tuning", "BC (joint)", "PPO + fine-tuning"]
eval:
  episodes: 100
# Settings of the tasks, which every agent row (ours, the thesis preset, GAIL) reads through
# the interpolations below: discounts, rollout length, training-time evaluation (curves
# only). Override one row with e.g. agent.gamma=..., all rows with task_settings.gamma=...
task_settings:
  gamma: 0.9               # Pendulum's discount ...
  target_gamma: 0.99       # ... and CartPole's: with 0.9 CartPole is not learnable
  n_steps: 200
  eval_every: 5
  eval_episodes: 20
# DTAIL-GAN, our settings (docs/results.md)
agent:
  gamma: ${task_settings.gamma}
  target_gamma: ${task_settings.target_gamma}
  n_steps: ${task_settings.n_steps}
  eval_every: ${task_settings.eval_every}
  eval_episodes: ${task_settings.eval_episodes}
  lr: 1.0e-3
  lr_schedule: linear      # every learning rate decays to 0 over each phase
  batch_size: 64
  target_kl: 0.005         # small PPO steps on the moving learned reward
  ppo_bc_weight: 20.0      # BC anchor on the task's demonstrations in every PPO minibatch
  disc_lr: 1.0e-4
  adapt_disc_lr: 3.0e-4    # the target's fresh D learns faster
  distill_weight: 1.0      # source retention (docs/results.md)
  task_heads: true         # one G per task on the shared embedding
  selection: final         # the policy at the end of each phase; no env signal
thesis_agent:
  gamma: ${task_settings.gamma}
  target_gamma: ${task_settings.target_gamma}
  n_steps: ${task_settings.n_steps}
  eval_every: ${task_settings.eval_every}
  eval_episodes: ${task_settings.eval_episodes}
gail_agent:
  gamma: ${task_settings.gamma}
  target_gamma: ${task_settings.target_gamma}
  n_steps: ${task_settings.n_steps}
  eval_every: ${task_settings.eval_every}
  eval_episodes: ${task_settings.eval_episodes}
# BC rows: epochs per task, and the network (the agents' shape; joint BC and BC + fine-tuning
# share E, with one G per task as our DTAIL-GAN)
bc:
  epochs: 200
  config: {task_heads: true}
checkpoint_every: 10
torch_threads: 1
