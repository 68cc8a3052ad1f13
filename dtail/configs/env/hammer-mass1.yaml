# Hammer domain shift (thesis table 3.4): body "Object" (the hammer) mass 1.0 instead of
# 0.253442; the variant carries the override, physics adds to it. See docs/envs.md.
name: hammer-mass1
physics: null
