# Adroit experts without planning (dtail.experts.adroit_expert): the scripted door
# controller (AdroitDoorExpert; door and its variants, ~0.3 s per episode) and the hammer's
# reference replay (AdroitHammerExpert; hammer and its variants, < 0.5 s per episode).
# Per-task parameters: expert/tuned/adroit.yaml; `params` overrides them, e.g.
#   dtail experiment=collect env=door expert=adroit n_demos=30 +expert.params.pull_ahead=0.4
#   dtail experiment=collect env=hammer-mass1 expert=adroit n_demos=20 +expert.params.verify=0
algo: adroit
params: {}
