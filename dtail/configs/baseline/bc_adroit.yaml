# BC on the Adroit tasks (door, hammer and their variants): the `bc` node of every Adroit
# experiment (placed there by `- /baseline/bc_adroit@bc` in its defaults).
# A wider ReLU network fitted longer, with the rate decaying to 0: on 30 door
# demonstrations, 90 / 97 % door success against 40 % with the agents' 64-64 tanh network at
# 200 epochs (training seeds 0 / 1, 30 episodes on evaluation base seed 50 — disjoint from the
# reported seeds 0-2; docs/results.md, "BC on the Adroit tasks").
epochs: 1000
config:
  embedding_hidden: [256, 256]
  generator_hidden: [256]
  activation: relu
  lr: 1.0e-3
  lr_schedule: linear
