# @package _global_
# Chapter 5, Pendulum → CartPole (continuous): thesis Tables 5.3–5.6, first column.
#   dtail experiment=dtail_pendulum_cartpole seed=0
#   dtail -m experiment=dtail_pendulum_cartpole seed=0,1,2 hydra/launcher=joblib_local
defaults:
  - override /agent: dtail_gan
  - override /schedule: bernoulli

job: dtail
experiment_name: dtail_pendulum_cartpole
source: {name: pendulum, physics: null}
target: {name: cartpole-continuous, physics: null}
demos:
  n_source: 30
  n_target: 15
  source_expert: {kind: ppo, total_timesteps: null}
  target_expert: {kind: ppo, total_timesteps: null}
  cache_dir: null          # default: $DTAIL_CACHE/demos or ~/.cache/dtail/demos
budget:
  source_timesteps: 400000
  adapt_timesteps: 480000
  ppo_source_timesteps: 200000
  ppo_target_timesteps: 480000
methods: ["PPO", "DTAIL-GAN", "DTAIL-GAN + fine-tuning", "PPO + fine-tuning"]
eval:
  episodes: 100
agent:
  gamma: 0.9               # Pendulum's discount ...
  target_gamma: 0.99       # ... and CartPole's: with 0.9 CartPole is not learnable
  n_steps: 200
  lr: 1.0e-3
  lr_schedule: linear      # every learning rate decays to 0 over each phase
  batch_size: 64
  target_kl: 0.005         # small PPO steps on the moving learned reward
  ppo_bc_weight: 20.0      # BC anchor on the task's demonstrations in every PPO minibatch
  disc_lr: 1.0e-4
  adapt_disc_lr: 3.0e-4    # the target's fresh D learns faster
  distill_weight: 1.0      # source retention (docs/results.md)
  task_heads: true         # one G per task on the shared embedding
  selection: oracle        # placeholder, set below
  eval_every: 5
  eval_episodes: 20
checkpoint_every: 10
torch_threads: 1
