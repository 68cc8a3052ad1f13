# @package _global_
# Chapter 3, domain adaptation Hammer → Hammer (mass 1) (Adroit): Table 3.4, second column.
# The same task and spaces, the hammer 4× heavier (dtail.envs variant hammer-mass1).
#   dtail experiment=dail_hammer_mass1 seed=0
# Demonstrations: the reference-replay hammer expert (expert=adroit, 100 % on hammer, < 1 s
# per episode; docs/experts.md) collects them on the first run, or point to a collection:
# demos.expert.kind=file +demos.expert.path=<npz> (demos.expert.kind=mpc: the MPPI planner).
defaults:
  - /protocol/domain_adaptation
  - /baseline/bc_adroit@bc   # BC: the Adroit settings
  - _self_

experiment_name: dail_hammer_mass1
expert_domain: {name: hammer, physics: null}
learner_domain: {name: hammer-mass1, physics: null}
demos:
  expert: {kind: adroit}
budget:
  dail_timesteps: 200000
  gail_timesteps: 200000
  trpo_timesteps: 200000   # TRPO on hammer's true reward: far below the thesis's budget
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
