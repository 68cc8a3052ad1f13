# @package _global_
# Chapter 3, domain adaptation Pendulum → Acrobot: thesis Table 3.3, first column.
#   dtail experiment=dail_pendulum_acrobot seed=0
#   dtail -m experiment=dail_pendulum_acrobot seed=0,1,2 hydra/launcher=joblib_local
#   python -m dtail.eval.aggregate multirun/<date>/<time>      # Table 3.3 over the seeds
# What every chapter-3 pair shares: configs/protocol/domain_adaptation.yaml.
defaults:
  - /protocol/domain_adaptation
  - _self_

experiment_name: dail_pendulum_acrobot
expert_domain: {name: pendulum, physics: null}
learner_domain: {name: acrobot, physics: null}
demos:
  # The thesis's experts are TRPO. sb3-contrib TRPO with the tuned settings reached 96 %
  # success on pendulum here (seed 0, 100 episodes), PPO 100 %: pendulum uses PPO,
  # acrobot TRPO (100 %) — docs/experiments.md.
  expert: {kind: ppo, total_timesteps: null}
# Ours here: Acrobot's episodes end only at the goal (the tip above the line) while
# Pendulum's never end, so an ending is valued as its last state held forever
# (absorbing_value: hold; the DAC counts would read every ending as un-expert-like), and
# λ = 0.1 (λ = 1 collapses F: D at chance, −500). Measured, 3 seeds (docs/results.md,
# "Table 3.3: Acrobot learnt by holding its endings"): hold + λ 0.1 −93.6, 98–100 %
# success; the preset (counts, λ 1) −500; the controls −500. Pendulum (Box(3)/Box(1)) and
# acrobot (Box(6)/Discrete(3)) differ in spaces: no GAIL or BC row.
dail_agent:
  absorbing_value: hold
  lam: 0.1
