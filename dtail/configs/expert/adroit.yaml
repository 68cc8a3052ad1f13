# The scripted Adroit door controller (dtail.experts.AdroitDoorExpert): door and its
# variants; no planning, ~0.1 s per episode. Per-task parameters: expert/tuned/adroit.yaml;
# `params` overrides them, e.g.
#   dtail experiment=collect env=door expert=adroit n_demos=30 +expert.params.pull_ahead=0.4
algo: adroit
params: {}
