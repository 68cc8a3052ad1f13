# Expert trained with SB3 PPO on the true env reward (tuned per task: expert/tuned/ppo.yaml).
algo: ppo
total_timesteps: null   # null: the tuned per-task budget
hyperparams: {}         # merged over the tuned ones (n_envs / normalize / policy allowed too)
path: null              # a saved expert (.zip) to load; null: <output_dir>/expert.zip
