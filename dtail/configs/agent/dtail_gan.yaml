# DTAIL-GAN (shared/DESIGN.md §4.1). Filled in by the agents issue.
name: dtail_gan
embedding_dim: 64
lr: 1.0e-4
