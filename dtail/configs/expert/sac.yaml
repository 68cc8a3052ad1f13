# Expert trained with SB3 SAC on the true env reward (Box actions only; expert/tuned/sac.yaml).
algo: sac
total_timesteps: null   # null: the tuned per-task budget
hyperparams: {}         # merged over the tuned ones (n_envs / normalize / policy allowed too)
path: null              # a saved expert (.zip) to load; null: <output_dir>/expert.zip
