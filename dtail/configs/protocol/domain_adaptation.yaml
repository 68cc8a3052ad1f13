# @package _global_
# The domain-adaptation protocol (thesis chapter 3, Tables 3.3 and 3.4): what every
# dail_* experiment shares. Not an experiment itself: each experiment/dail_*.yaml names the
# two domains, its expert and what it changes, e.g.
#   dtail experiment=dail_pendulum_acrobot seed=0
#   dtail -m experiment=dail_pendulum_acrobot seed=0,1,2 hydra/launcher=joblib_local
#   python -m dtail.eval.aggregate multirun/<date>/<time>      # Table 3.3 over the seeds
defaults:
  # the agent presets (dtail/configs/agent/), composed where this installation has them
  - optional /agent@dail_agent: dail_gan
  - optional /agent@dail_thesis_agent: dail_gan_thesis
  - _self_

job: domain_adaptation
experiment_name: ???
# A sweep point's label (null: none). Its rows are "<method> [<variant>]" in result.json,
# results.md and the aggregate, e.g. the λ sweep (docs/experiments.md):
#   dtail -m experiment=<pair> 'methods=["DAIL-GAN"]' dail_agent.lam=0.1,1,10 seed=0,1,2 \
#       'variant=lam=${dail_agent.lam}'
variant: null
expert_domain: ???         # {name, physics}: where the demonstrations come from
learner_domain: ???        # {name, physics}: where the learner acts (no demonstrations)
demos:
  n: 20                    # successful expert-domain demonstrations (thesis: 20)
  expert: ???              # {kind, ...}: the expert-domain expert (the experiment's)
  cache_dir: null          # default: $DTAIL_CACHE/demos or ~/.cache/dtail/demos
budget:
  dail_timesteps: 200000   # DAIL-GAN (both presets): what Table 3.3 was measured with
  gail_timesteps: 500000   # GAIL (only where both domains have the same spaces)
  trpo_timesteps: null     # TRPO upper bound; null: the tuned budget (expert/tuned/trpo.yaml)
  gama_iterations: 5000    # GAMA-PA: alignment iterations (no env steps: demonstrations only)
  gama_bc_epochs: 300      # GAMA-PA: BC epochs of the expert-domain policy
# The rows of Table 3.3 (dtail.experiments.protocols.methods("domain_adaptation")). GAIL and
# BC imitate the expert-domain demonstrations in the learner domain as they are, which needs
# the same spaces: a pair whose spaces differ refuses them before any training.
# "DAIL-GAN (untrained D)" is the control: dail_agent with disc_updates 0 (a near-constant
# reward, the absorbing logit 0); "DAIL-GAN (ending only)" the second: F, G, D at init while
# the absorbing counts accrue (D knows only whether the expert's episodes end).
# "GAMA-PA": the chapter-3 baseline (dtail.baselines.GAMAPA), zero-shot through learned maps.
methods: ["DAIL-GAN", "DAIL-GAN (thesis)", "DAIL-GAN (untrained D)", "DAIL-GAN (ending only)",
          "GAMA-PA", "TRPO"]
eval:
  episodes: 100
# DAIL-GAN, ours and the thesis's settings (dtail.agents.DAILGANConfig): the presets
# agent=dail_gan / agent=dail_gan_thesis, with what the experiment changes
dail_agent: {}
dail_thesis_agent: {}
# GAIL in the learner domain (dtail.agents.GAILConfig; read only when GAIL is in methods)
gail_agent:
  learner: trpo
  gamma: 0.99
# GAMA-PA: overrides of configs/baseline/gama_pa.yaml (null: its settings)
gama_agent: null
# BC in the learner domain (read only when BC is in methods)
bc:
  epochs: 200
  config: {}
checkpoint_every: 10
torch_threads: 1
