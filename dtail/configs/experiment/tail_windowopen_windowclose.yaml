# @package _global_
# Chapter 4, task adaptation WindowOpen → WindowClose (Meta-World v3, scripted experts):
# Table 4.3, second column.
#   dtail experiment=tail_windowopen_windowclose seed=0
defaults:
  - /protocol/task_adaptation
  - _self_

experiment_name: tail_windowopen_windowclose
source: {name: window-open, physics: null}
target: {name: window-close, physics: null}
demos:
  source_expert: {kind: scripted}
  target_expert: {kind: scripted}
budget:
  tail_timesteps: 300000   # measured (docs/agents.md, TAIL-GAN): 100 % at 300k, seed 0
  ppo_source_timesteps: 300000   # as in dtail_windowopen_windowclose
  ppo_target_timesteps: 300000
  nfqi_source_iterations: 150    # NFQI + TA-TL (one 500-step episode per iteration): seed 0
  nfqi_target_iterations: 150    # 65 % target success in 332 s, 9 actions (40 + 40: 0 %); docs/baselines.md
# NFQI + TA-TL on Box(4): 5 levels → the axes set of 17 actions (stand still, ±0.5 and ±1 along
# x, y, z and the gripper); Meta-World rewards (0–10 per step) × 0.1. 5 levels since session 21,
# by the rule fixed before seeds 3 and 4 ran: target success over seeds 0–4 46.8 ± 37.4 % with
# 17 actions against 17.4 ± 18.3 % with 9 (3 levels; docs/baselines.md, "Seeds 3 and 4")
nfqi_tatl:
  source: {action_levels: 5, reward_scale: 0.1, gamma: 0.99, episodes_per_iteration: 1,
           warmup_episodes: 2}
  target: {action_levels: 5, reward_scale: 0.1, gamma: 0.99, episodes_per_iteration: 1,
           warmup_episodes: 0}
  mapping_episodes: 5
# TAIL-GAN on Meta-World: PPO with GAIL's chapter-5 step settings (as dtail_windowopen_
# windowclose's task_settings). With the preset's TRPO it reached 0 % at 200k and 600k steps
# (runs/ch4w); with these, 100 % at 300k (seed 0, docs/agents.md). The literal preset keeps
# the thesis's settings. ppo_bc_weight: the BC anchor on the 15 target demonstrations in every
# PPO minibatch, as our chapter-5 DTAIL-GAN: 100 % on 3 seeds (runs/ch4bc, session 7) where
# it was 0 / 7 / 12 % without — but the untrained-D control with the same anchor reaches
# 100 % too (docs/results.md, Table 4.3).
tail_agent: {learner: ppo, n_epochs: 5, target_kl: 0.01, n_steps: 200, ppo_bc_weight: 20.0}
