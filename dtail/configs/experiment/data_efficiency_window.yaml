# @package _global_
# The data-efficiency protocol (experiment=data_efficiency) on WindowOpen → WindowClose.
#   dtail experiment=data_efficiency_window
defaults:
  - dtail_windowopen_windowclose
  - _self_

job: data_efficiency
experiment_name: data_efficiency_windowopen_windowclose
data_efficiency:
  n_demos: [1, 2, 4, 8, 16, 30]
  subsample: [1, 20]
  methods: ["BC", "GAIL", "DTAIL-GAN", "DTAIL-GAN (thesis)"]
  seeds: [0, 1, 2]
  adversarial_where_bc_below: null
eval:
  episodes: 100
