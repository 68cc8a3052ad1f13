# PPO + fine-tuning baseline (dtail.baselines.PPOFineTune) and the fallback settings of
# dtail.baselines.train_ppo. One SB3 PPO model over zero-padded spaces: trained on the
# source task with the true reward, then trained on the target task, weights and Adam state
# carried over. See docs/baselines.md.
#
# The hyper-parameters are one set for both tasks of a pair (the model's discount, GAE λ
# and rollout size are those of a single PPO object). They mix rl-baselines3-zoo's tuned
# Pendulum-v1 (gSDE, sde_sample_freq 4, lr 1e-3, clip 0.2, ent_coef 0) and CartPole-v1
# (n_steps 256 per env at 8 envs ≈ their 8 × 32 × many updates, batch 256, 20 epochs)
# settings, with γ = 0.95 and GAE λ = 0.9 between the two: zoo's Pendulum γ = 0.9 does not
# learn cartpole-continuous (0 % success after 131k steps), while γ = 0.95 learns both on a
# 2-core CPU (measurements in docs/baselines.md).
name: ppo_finetune
source: pendulum
target: cartpole-continuous
n_envs: 8
one_hot_task: false          # append a one-hot task id to the padded observation
total_timesteps:             # the budgets of benchmarks/baseline_finetune.py
  source: 100000
  target: 100000
hyperparams:                 # keyword arguments of stable_baselines3.PPO, plus `normalize`
  policy: MlpPolicy
  n_steps: 256
  batch_size: 256
  n_epochs: 20
  gamma: 0.95
  gae_lambda: 0.9
  learning_rate: 1.0e-3      # a float, or "lin_<float>" for a linear decay (rl-zoo style)
  clip_range: 0.2            # a float, or "lin_<float>"
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  use_sde: true
  sde_sample_freq: 4
  normalize: false           # true or VecNormalize kwargs: per-task observation statistics
  policy_kwargs: {}          # e.g. {net_arch: [64, 64], activation_fn: tanh, log_std_init: 0}
