# AdroitHandDoor-v1 (39 / Box(28), horizon 200); success: info["success"] on >= 25 steps
name: door
# MuJoCo overrides, e.g. {geom_friction: {"body:door": [4, 4, 4]}}; see docs/envs.md
physics: null
