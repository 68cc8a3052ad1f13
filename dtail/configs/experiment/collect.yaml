# @package _global_
# Train (or load) an expert and collect demonstrations:
#   dtail experiment=collect env=pendulum expert=ppo n_demos=30
job: collect
n_demos: 30
only_successful: true
max_attempts: null
# where the demonstrations are written (default: the run folder)
demos_path: null
