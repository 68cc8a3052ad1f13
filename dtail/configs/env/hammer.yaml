# AdroitHandHammer-v1 (46 / Box(26), horizon 200); success: info["success"] on >= 25 steps
name: hammer
# MuJoCo overrides, e.g. {body_mass: {Object: 1.0}}; see docs/envs.md
physics: null
