# Run multirun sweeps (seeds, experiments) in parallel local processes.
defaults:
  - joblib
n_jobs: 2
