# @package _global_
# Chapter 3, domain adaptation Door → Door (friction 4) (Adroit): Table 3.4, first column.
# The same task and spaces, the door leaf's friction 4× (dtail.envs variant door-friction4).
#   dtail experiment=dail_door_friction4 seed=0
# Demonstrations: the scripted door controller (expert=adroit, 95 % on door, ~0.3 s per
# episode; docs/experts.md), collected on the first run and cached.
defaults:
  - /protocol/domain_adaptation
  - /baseline/bc_adroit@bc   # BC: the Adroit settings
  - _self_

experiment_name: dail_door_friction4
expert_domain: {name: door, physics: null}
learner_domain: {name: door-friction4, physics: null}
demos:
  expert: {kind: adroit}
budget:
  dail_timesteps: 200000
  gail_timesteps: 200000
  trpo_timesteps: 200000   # TRPO on door's true reward: far below the thesis's budget
# The same spaces in both domains, so GAIL and BC (the expert-domain demonstrations imitated
# in the learner domain as they are) run here — what a domain adaptation method must beat.
# GAMA-PA: its alignment tasks are the first part of the task, done by each domain's own
# scripted expert and held (dtail.baselines.alignment_tasks; docs/baselines.md).
methods: ["DAIL-GAN", "DAIL-GAN (thesis)", "DAIL-GAN (untrained D)", "DAIL-GAN (ending only)",
          "GAMA-PA", "GAIL", "BC", "TRPO"]
# Thesis Table 3.2's high-dimensional sizes (F 128-128 → 64, G and D 128-64)
# with the preset's DAC counts and λ 1
dail_agent: {size: high}
dail_thesis_agent: {size: high}
gail_agent:
  learner: ppo
  gamma: 0.99
