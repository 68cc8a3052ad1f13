# Tuned settings of sb3-contrib TRPO experts (true env reward), per dtail task.
# Same layout and lookup as tuned/ppo.yaml. Source: rl-baselines3-zoo hyperparams/trpo.yml
# (CartPole-v1, Pendulum-v1, Acrobot-v1); not measured here unless docs/experts.md says so.

default:
  total_timesteps: 1000000
  n_envs: 2
  normalize: {norm_obs: true, norm_reward: true}
  policy: MlpPolicy
  hyperparams:
    n_steps: 1024
    batch_size: 128
    gamma: 0.99
    gae_lambda: 0.95
    cg_max_steps: 25
    cg_damping: 0.1
    n_critic_updates: 20
    learning_rate: 1.0e-3

tasks:
  cartpole:
    total_timesteps: 100000
    n_envs: 2
    normalize: false
    policy: MlpPolicy
    hyperparams:
      n_steps: 512
      batch_size: 512
      cg_damping: 1.0e-3
      gae_lambda: 0.98
      gamma: 0.99
      learning_rate: 1.0e-3
      n_critic_updates: 20

  cartpole-continuous:
    total_timesteps: 100000
    n_envs: 2
    normalize: false
    policy: MlpPolicy
    hyperparams:
      n_steps: 512
      batch_size: 512
      cg_damping: 1.0e-3
      gae_lambda: 0.98
      gamma: 0.99
      learning_rate: 1.0e-3
      n_critic_updates: 20

  pendulum:
    total_timesteps: 100000
    n_envs: 2
    normalize: false
    policy: MlpPolicy
    hyperparams:
      n_steps: 1024
      gamma: 0.9
      n_critic_updates: 15
      use_sde: true
      sde_sample_freq: 4

  acrobot:
    total_timesteps: 100000
    n_envs: 2
    normalize: {norm_obs: true, norm_reward: false}
    policy: MlpPolicy
    hyperparams:
      n_steps: 1024
