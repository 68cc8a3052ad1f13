# @package _global_
# Success against the number of demonstrations (full and subsampled 1-in-20) for BC, GAIL
# and DTAIL-GAN (ours and the thesis's), Pendulum → CartPole (docs/results.md):
#   dtail experiment=data_efficiency
# The agents' and BC's settings are the chapter-5 experiment's.
defaults:
  - dtail_pendulum_cartpole
  - _self_

job: data_efficiency
experiment_name: data_efficiency_pendulum_cartpole
demos:                      # at most this many per task (the chapter-5 run's cache)
  n_source: 30
  n_target: 15
data_efficiency:
  n_demos: [1, 2, 4, 8, 16, 30]
  subsample: [1, 20]        # keep every transition / every 20th (the GAIL paper)
  methods: ["BC", "GAIL", "DTAIL-GAN", "DTAIL-GAN (thesis)"]
  seeds: [0, 1, 2]
  adversarial_where_bc_below: null   # e.g. 0.8: GAIL / DTAIL-GAN only where BC < 80 %
eval:
  episodes: 100
