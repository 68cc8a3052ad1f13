# @package _global_
# Continual adaptation over five Meta-World tasks (issue 15 §1, docs/continual.md):
#   dtail experiment=continual_metaworld seed=0
#   dtail experiment=continual_metaworld continual.methods='[DTAIL-GAN]' continual.schedules='[retention]'
# The agent's settings are WindowOpen → WindowClose's (dtail_windowopen_windowclose).
defaults:
  - dtail_windowopen_windowclose
  - _self_

job: continual
experiment_name: continual_metaworld
continual:
  tasks: [window-open, window-close, faucet-open, faucet-close, button-press]
  methods: ["DTAIL-GAN", "DTAIL-GAN + fine-tuning", "BC + ER", "BC + fine-tuning"]
  schedules: [retention, bernoulli]     # one DTAIL-GAN row per review selector
  schedule_params:
    bernoulli: {lam: 0.1}               # review with probability λ, uniform over earlier tasks
    retention: {threshold: 0.5, epsilon: 0.01, min_interval: 2, carry_over: false}
    forgetting_curve: {initial_strength: 5.0, growth: 1.5, threshold: 0.5}
  expert: {kind: scripted}             # the demonstrations of every task ...
  experts: null                         # ... or a list of one spec per task (e.g. kind: file)
  n_first: 30                           # demonstrations of the first task ...
  n_later: 15                           # ... and of each later one
  first_timesteps: 300000               # env steps of task 0 (DTAIL-GAN rows)
  task_timesteps: 300000                # env steps per later task, reviews included
  er_memory_demos: null                 # BC + ER: demonstrations kept per earlier task (null: all)
  eval_next: true                       # evaluate task i+1 zero-shot after task i (GEM's FWT)
task_settings:
  eval_episodes: 2                      # training-time curves of every known task (curves only)
eval:
  episodes: 100
