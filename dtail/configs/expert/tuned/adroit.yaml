# Parameters of the scripted Adroit door controller (dtail.experts.AdroitDoorExpert) per
# task; a variant without an entry (or any physics= override) uses its base task's.
# Names and starting values: dtail.experts.adroit.DOOR_DEFAULTS. Found by random search
# on training seeds (docs/experts.md, "Scripted door controller"); measured there.
tasks:
  door:
    reach_dx: 0.0349
    reach_dy: -0.0505
    reach_dz: 0.0354
    ik_step: 0.2
    press_step: 0.2859
    grasp_steps: 2
    finger_close: 0.9673
    thumb_close: -0.3287
    turn_dz: -0.0999
    latch_open: 1.4
    pull_ahead: 0.4803
    pull_out: 0.1
    pull_dz: -0.0285
    regrasp_dist: 1.0
