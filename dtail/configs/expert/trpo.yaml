# Expert trained with sb3-contrib TRPO on the true env reward (tuned: expert/tuned/trpo.yaml).
algo: trpo
total_timesteps: null   # null: the tuned per-task budget
hyperparams: {}         # merged over the tuned ones (n_envs / normalize / policy allowed too)
path: null              # a saved expert (.zip) to load; null: <output_dir>/expert.zip
