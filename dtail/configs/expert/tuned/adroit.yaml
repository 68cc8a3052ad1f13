# Parameters of the Adroit experts per task (door: dtail.experts.AdroitDoorExpert; hammer:
# dtail.experts.AdroitHammerExpert); a variant without an entry (or any physics= override)
# uses its base task's. Door: names and starting values dtail.experts.adroit.DOOR_DEFAULTS,
# found by random search on training seeds (docs/experts.md, "Scripted door controller");
# measured there.
tasks:
  # door-friction4 has no entry: it uses these (tuned on door and door-friction4 together)
  door:
    reach_dx: 0.0653
    reach_dy: -0.0605
    reach_dz: 0.0615
    ik_step: 0.1147
    press_step: 0.3989
    grasp_steps: 2
    finger_close: 0.8782
    thumb_close: -0.3768
    turn_dz: -0.0579
    latch_open: 1.3308
    pull_ahead: 0.5397
    pull_out: 0.1659
    pull_dz: -0.0014
    regrasp_dist: 0.2229
  # hammer-mass1 has no entry: it uses these, with its own references (the library,
  # dtail/experts/data/hammer_references.npz, has references made in each task's model).
  # Names and defaults: dtail.experts.adroit_hammer.HAMMER_DEFAULTS (not tuned).
  hammer:
    verify: 1
    min_success_steps: 30
    search_tries: 30
    search_std: 0.1
    search_from: 10
