# @package _global_
# Chapter 4, task adaptation Pendulum → CartPole (continuous): thesis Table 4.3, first column.
#   dtail experiment=tail_pendulum_cartpole seed=0
#   dtail -m experiment=tail_pendulum_cartpole seed=0,1,2 hydra/launcher=joblib_local
#   python -m dtail.eval.aggregate multirun/<date>/<time>      # Table 4.3 over the seeds
# What every chapter-4 pair shares: configs/protocol/task_adaptation.yaml.
defaults:
  - /protocol/task_adaptation
  - _self_

experiment_name: tail_pendulum_cartpole
source: {name: pendulum, physics: null}
target: {name: cartpole-continuous, physics: null}
demos:
  # PPO experts (thesis ch. 4); the same cached collections as dtail_pendulum_cartpole
  source_expert: {kind: ppo, total_timesteps: null}
  target_expert: {kind: ppo, total_timesteps: null}
budget:
  tail_timesteps: 200000   # TAIL-GAN (both presets), both tasks together (Table 4.3)
  ppo_source_timesteps: 200000   # PPO + fine-tuning, as in dtail_pendulum_cartpole
  ppo_target_timesteps: 480000
  nfqi_source_iterations: 30     # NFQI + TA-TL: NFQI iterations (2 episodes each) on the source
  nfqi_target_iterations: 120    # ... and on the target (docs/baselines.md)
