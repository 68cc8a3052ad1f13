# @package _global_
# Chapter 4, task adaptation Pendulum → CartPole (continuous): thesis Table 4.3, first column.
#   dtail experiment=tail_pendulum_cartpole seed=0
#   dtail -m experiment=tail_pendulum_cartpole seed=0,1,2 hydra/launcher=joblib_local
#   python -m dtail.eval.aggregate multirun/<date>/<time>      # Table 4.3 over the seeds
defaults:
  # the agent presets (dtail/configs/agent/), composed where this installation has them
  - optional /agent@tail_agent: tail_gan
  - optional /agent@tail_literal_agent: tail_gan_literal
  - _self_

job: task_adaptation
experiment_name: tail_pendulum_cartpole
# A sweep point's label (null: none): its rows are "<method> [<variant>]" (docs/experiments.md)
variant: null
source: {name: pendulum, physics: null}
target: {name: cartpole-continuous, physics: null}
demos:
  n_source: 30
  n_target: 15
  # PPO experts (thesis ch. 4); the same cached collections as dtail_pendulum_cartpole
  source_expert: {kind: ppo, total_timesteps: null}
  target_expert: {kind: ppo, total_timesteps: null}
  cache_dir: null          # default: $DTAIL_CACHE/demos or ~/.cache/dtail/demos
budget:
  tail_timesteps: 200000   # TAIL-GAN (both presets), both tasks together (Table 4.3)
  ppo_source_timesteps: 200000   # PPO + fine-tuning, as in dtail_pendulum_cartpole
  ppo_target_timesteps: 480000
  nfqi_source_iterations: 30     # NFQI + TA-TL: NFQI iterations (2 episodes each) on the source
  nfqi_target_iterations: 120    # ... and on the target (docs/baselines.md)
# The rows of Table 4.3 (dtail.experiments.protocols.methods("task_adaptation")).
# "TAIL-GAN (untrained D)" is the control: tail_agent with disc_updates 0 (a near-constant
# reward, the absorbing logit 0); "TAIL-GAN (ending only)" the second: no network trained
# while the absorbing counts accrue (D knows only whether the demonstrations' episodes end).
methods: ["TAIL-GAN", "TAIL-GAN (literal)", "TAIL-GAN (untrained D)", "TAIL-GAN (ending only)",
          "PPO + fine-tuning", "BC", "NFQI + TA-TL"]
eval:
  episodes: 100
# TAIL-GAN, ours (target discriminator on the 15 target demonstrations next to L_F) and the
# literal Algorithm 3 (source-likeness reward only) (dtail.agents.TAILGANConfig): the
# presets agent=tail_gan / agent=tail_gan_literal, with what this experiment changes
tail_agent: {}
tail_literal_agent: {}
# PPO + fine-tuning: overrides of configs/baseline/ppo_finetune.yaml (null: its settings)
ppo_finetune: null
# NFQI + TA-TL: overrides of configs/baseline/nfqi_tatl.yaml (null: its settings)
nfqi_tatl: null
# BC on the target demonstrations
bc:
  epochs: 200
  config: {}
checkpoint_every: 10
torch_threads: 1
