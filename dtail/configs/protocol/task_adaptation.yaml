# @package _global_
# The task-adaptation protocol (thesis chapter 4, Table 4.3): what every tail_* experiment
# shares. Not an experiment itself: each experiment/tail_*.yaml names the source and target
# tasks, their experts, budgets and what it changes, e.g.
#   dtail experiment=tail_pendulum_cartpole seed=0
#   dtail -m experiment=tail_pendulum_cartpole seed=0,1,2 hydra/launcher=joblib_local
#   python -m dtail.eval.aggregate multirun/<date>/<time>      # Table 4.3 over the seeds
defaults:
  # the agent presets (dtail/configs/agent/), composed where this installation has them
  - optional /agent@tail_agent: tail_gan
  - optional /agent@tail_literal_agent: tail_gan_literal
  - _self_

job: task_adaptation
experiment_name: ???
# A sweep point's label (null: none): its rows are "<method> [<variant>]" (docs/experiments.md)
variant: null
source: ???                # {name, physics}: the task learnt first, 30 demonstrations
target: ???                # {name, physics}: the task adapted to, 15 demonstrations
demos:
  n_source: 30
  n_target: 15
  source_expert: ???       # {kind, ...}
  target_expert: ???
  cache_dir: null          # default: $DTAIL_CACHE/demos or ~/.cache/dtail/demos
budget:
  tail_timesteps: ???      # TAIL-GAN (both presets), both tasks together (Table 4.3)
  ppo_source_timesteps: ???      # PPO + fine-tuning
  ppo_target_timesteps: ???
  nfqi_source_iterations: ???    # NFQI + TA-TL: NFQI iterations on the source
  nfqi_target_iterations: ???    # ... and on the target (docs/baselines.md)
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
# presets agent=tail_gan / agent=tail_gan_literal, with what the experiment changes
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
