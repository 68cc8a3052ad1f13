# @package _global_
# Chapter 4, task adaptation Door → Hammer (Adroit): Table 4.3, third column.
#   dtail experiment=tail_door_hammer seed=0
# Demonstrations: by default the scripted experts (expert=adroit) collect them on the first
# run and they are cached (door: the phase controller, 95 %, ~0.3 s per episode; hammer: the
# reference replay, 100 %, < 1 s per episode; docs/experts.md). With
# demonstrations at hand instead:
#   a local Minari / D4RL human dataset:
#     demos.source_expert.kind=minari +demos.source_expert.path=D4RL/door/human-v2
#     demos.target_expert.kind=minari +demos.target_expert.path=D4RL/hammer/human-v2
#   (under $MINARI_DATASETS_PATH), or collections made beforehand:
#     dtail experiment=collect env=door expert=adroit n_demos=30
#     dtail experiment=collect env=hammer expert=adroit n_demos=15
#     demos.source_expert.kind=file +demos.source_expert.path=<door demos.npz> (same for target)
defaults:
  - /protocol/task_adaptation
  - /baseline/bc_adroit@bc   # BC: the Adroit settings
  - _self_

experiment_name: tail_door_hammer
source: {name: door, physics: null}
target: {name: hammer, physics: null}
demos:
  source_expert: {kind: adroit}   # AdroitDoorExpert (95 % on door)
  target_expert: {kind: adroit}   # AdroitHammerExpert (100 % on hammer, docs/experts.md)
budget:
  tail_timesteps: 2000000        # TAIL-GAN's settings below (docs/results.md, session 29)
  ppo_source_timesteps: 1000000  # as in dtail_door_hammer
  ppo_target_timesteps: 500000
  nfqi_source_iterations: 30     # NFQI + TA-TL; not measured on Adroit
  nfqi_target_iterations: 60
# NFQI + TA-TL on Box(28)/Box(26): 3 levels → the axes sets (57 / 53 actions); not tuned
nfqi_tatl:
  source: {action_levels: 3, reward_scale: 0.1}
  target: {action_levels: 3, reward_scale: 0.1}
# TAIL-GAN (ours) on Door → Hammer: TRPO's step sizes decayed linearly to 0 over the 2M
# steps, F's variance floor μ = 10 and a smaller initial σ (log σ −1.0; TRPO barely moves
# it); what each gets: docs/results.md, sessions 28–29. TAIL-GAN (literal) keeps the
# thesis's settings (at this budget); the two controls are tail_agent with its networks of
# the reward left untrained, so they get these too.
tail_agent: {lr_schedule: linear, feature_spread: 10.0, log_std_init: -1.0}
