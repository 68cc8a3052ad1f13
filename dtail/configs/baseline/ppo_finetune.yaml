# PPO + fine-tuning baseline (dtail.baselines.PPOFineTune) and the fallback settings of
# dtail.baselines.train_ppo. One SB3 PPO model over zero-padded spaces: trained on the
# source task with the true reward, then trained on the target task, weights and Adam state
# carried over. See docs/baselines.md.
#
# One set of hyper-parameters serves both tasks of a pair (discount, GAE λ and rollout size
# belong to the single PPO object). It mixes rl-baselines3-zoo's tuned Pendulum-v1 (gSDE
# with sde_sample_freq 4, lr 1e-3, clip 0.2, ent_coef 0) and CartPole-v1 (linear lr and clip
# decay, batch 256, 20 epochs, short rollouts) settings, with γ = 0.95 and GAE λ = 0.9 in
# between: zoo's Pendulum γ = 0.9 does not learn cartpole-continuous (0 % after 131k steps)
# and γ = 0.98 / λ = 0.8 failed to fine-tune to it in 100k steps; a constant lr 1e-3 made the
# target phase oscillate between 0 and 100 % success. Schedules restart in each phase.
# Measurements (2-core CPU): docs/baselines.md.
name: ppo_finetune
source: pendulum
target: cartpole-continuous
n_envs: 8
one_hot_task: false          # append a one-hot task id to the padded observation
total_timesteps:             # the budgets of benchmarks/baseline_finetune.py
  source: 100000
  target: 150000
hyperparams:                 # keyword arguments of stable_baselines3.PPO, plus `normalize`
  policy: MlpPolicy
  n_steps: 256
  batch_size: 256
  n_epochs: 20
  gamma: 0.95
  gae_lambda: 0.9
  learning_rate: lin_1.0e-3  # a float, or "lin_<float>": linear decay to 0 over each phase
  clip_range: lin_0.2        # a float, or "lin_<float>"
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  use_sde: true
  sde_sample_freq: 4
  normalize: false           # true or VecNormalize kwargs: per-task observation statistics
  policy_kwargs: {}          # e.g. {net_arch: [64, 64], activation_fn: tanh, log_std_init: 0}
