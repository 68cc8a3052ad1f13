# dtail's root config. Pick an experiment: `dtail experiment=<name>`; list groups: `dtail --help`.
defaults:
  - _self_
  - env: pendulum
  - expert: ppo
  - agent: dtail_gan
  - agent@thesis_agent: dtail_gan_thesis
  - agent@gail_agent: gail
  - schedule: bernoulli
  - experiment: null

# The job an experiment runs (see dtail/cli.py: JOBS).
job: info
# Master seed of the run; every component derives its seed from it.
seed: 0
# Where results, checkpoints and logs go (Hydra's run folder by default).
output_dir: ${hydra:runtime.output_dir}
