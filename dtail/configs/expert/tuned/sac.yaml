# Tuned settings of SB3 SAC experts (true env reward), per dtail task. SAC needs a Box action
# space: cartpole and acrobot (Discrete) are refused. Same layout and lookup as
# tuned/ppo.yaml. Source: rl-baselines3-zoo hyperparams/sac.yml (Pendulum-v1, MuJoCo
# defaults); not measured here unless docs/experts.md says so.

default:
  total_timesteps: 1000000
  n_envs: 1
  normalize: false
  policy: MlpPolicy
  hyperparams:
    learning_starts: 10000
    batch_size: 256
    buffer_size: 1000000

tasks:
  pendulum:
    total_timesteps: 20000
    n_envs: 1
    normalize: false
    policy: MlpPolicy
    hyperparams:
      learning_rate: 1.0e-3

  cartpole-continuous:
    total_timesteps: 50000
    n_envs: 1
    normalize: false
    policy: MlpPolicy
    hyperparams:
      learning_rate: 1.0e-3
      learning_starts: 1000
