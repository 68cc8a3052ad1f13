# @package _global_
# Chapter 5, WindowOpen → WindowClose (Meta-World v3, scripted experts).
defaults:
  - dtail_pendulum_cartpole
  - _self_

experiment_name: dtail_windowopen_windowclose
source: {name: window-open, physics: null}
target: {name: window-close, physics: null}
demos:
  source_expert: {kind: scripted}
  target_expert: {kind: scripted}
budget:                    # what 2 CPU cores allow for 3 seeds (docs/results.md)
  source_timesteps: 300000
  adapt_timesteps: 300000
  ppo_source_timesteps: 300000
  ppo_target_timesteps: 300000
methods: ["PPO", "DTAIL-GAN", "DTAIL-GAN (thesis)", "DTAIL-GAN + fine-tuning",
          "GAIL + fine-tuning", "BC", "BC + fine-tuning", "BC (joint)", "PPO + fine-tuning"]
task_settings:
  gamma: 0.99
  target_gamma: 0.99
  n_steps: 200
  eval_every: 10           # 500-step episodes: evaluate less often than on Pendulum
  eval_episodes: 10
agent:
  target_kl: 0.01          # measured with these two (docs/results.md); Pendulum's
  lr_schedule: constant    # runs moved on to 0.005 and linear
  selection: demo_loss     # constant lr: keep the policy closest to the demonstrations
