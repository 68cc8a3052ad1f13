# Sampling-based MPC (MPPI) planning with copies of the MuJoCo state: door, hammer and their
# variants. Per-task settings: expert/tuned/mpc.yaml; `params` overrides them, e.g.
#   dtail experiment=collect env=door expert=mpc n_demos=3 +expert.params.n_samples=64
algo: mpc
params: {}
