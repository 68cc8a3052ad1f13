# Door domain shift (thesis table 3.4): the door leaf's three geoms (body "door") get
# friction [4, 4, 4]; the variant carries the override, physics adds to it. See docs/envs.md.
name: door-friction4
physics: null
