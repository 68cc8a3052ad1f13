# Tuned settings of SB3 PPO experts (trained on the true env reward), per dtail task.
#
# Read by dtail.experts.tuned_settings("ppo", task); see docs/experts.md for the measured
# results. Lookup order: tasks.<task>, else tasks.<the task a variant derives from>
# (door-friction4 -> door), else `default`. Per entry:
#   total_timesteps  training budget in env steps
#   n_envs           copies of the env in one DummyVecEnv (single process), seeds seed+i
#   normalize        false, or {norm_obs: bool, norm_reward: bool} (a VecNormalize wrapper,
#                    saved next to the model as <stem>_vecnormalize.pkl)
#   policy           SB3 policy name
#   hyperparams      keyword arguments of the algorithm; "lin_<x>" is a linear decay from x
#                    to 0 over training; policy_kwargs.activation_fn by name (tanh, relu, …)
# Sources: rl-baselines3-zoo hyperparams/ppo.yml (CartPole-v1, Pendulum-v1, Acrobot-v1),
# budgets and deviations measured on a 2-core CPU (docs/experts.md).

default:
  total_timesteps: 1000000
  n_envs: 4
  normalize: {norm_obs: true, norm_reward: true}
  policy: MlpPolicy
  hyperparams:
    n_steps: 512
    batch_size: 64
    gae_lambda: 0.95
    gamma: 0.99
    n_epochs: 10
    ent_coef: 0.0
    learning_rate: 3.0e-4
    clip_range: 0.2

tasks:
  cartpole:
    total_timesteps: 100000
    n_envs: 8
    normalize: false
    policy: MlpPolicy
    hyperparams:
      n_steps: 32
      batch_size: 256
      gae_lambda: 0.8
      gamma: 0.98
      n_epochs: 20
      ent_coef: 0.0
      learning_rate: lin_0.001
      clip_range: lin_0.2

  cartpole-continuous:
    total_timesteps: 100000
    n_envs: 8
    normalize: false
    policy: MlpPolicy
    hyperparams:
      n_steps: 32
      batch_size: 256
      gae_lambda: 0.8
      gamma: 0.98
      n_epochs: 20
      ent_coef: 0.0
      learning_rate: lin_0.001
      clip_range: lin_0.2

  pendulum:
    total_timesteps: 100000
    n_envs: 4
    normalize: false
    policy: MlpPolicy
    hyperparams:
      n_steps: 1024
      gae_lambda: 0.95
      gamma: 0.9
      n_epochs: 10
      ent_coef: 0.0
      learning_rate: 1.0e-3
      clip_range: 0.2
      use_sde: true
      sde_sample_freq: 4

  acrobot:
    total_timesteps: 300000
    n_envs: 16
    normalize: {norm_obs: true, norm_reward: false}
    policy: MlpPolicy
    hyperparams:
      n_steps: 256
      gae_lambda: 0.94
      gamma: 0.99
      n_epochs: 4
      ent_coef: 0.0
