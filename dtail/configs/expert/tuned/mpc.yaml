# Settings of the MPPI expert (dtail.experts.MPPIExpert) per base task; variants
# (door-friction4, hammer-mass1) use their base task's. Fields: dtail.experts.MPPIConfig
# (reward_weights: DoorReward / HammerReward DEFAULT_WEIGHTS). Measured: docs/experts.md.
default:
  horizon: 16
  n_samples: 32
  n_iterations: 1
  noise_std: 0.3
  noise_beta: 0.5
  temperature: 0.1
  gamma: 1.0
  reward: shaped
  reward_weights: null

tasks:
  door: {}
  hammer:
    horizon: 24
    noise_std: 0.5
