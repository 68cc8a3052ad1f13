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
  # Stop planning (hold the last action) once the task's per-step success test has held
  # for 3 consecutive steps; planning resumes if it stops holding. Saves the planner's
  # time after the door is open / the nail is in (docs/experts.md).
  hold_when_solved: 3

tasks:
  door: {}
  hammer:
    horizon: 24
    noise_std: 0.5
