# Expert trained with SB3 PPO on the true reward.
algo: ppo
total_timesteps: null   # null: the tuned per-task budget
hyperparams: {}
