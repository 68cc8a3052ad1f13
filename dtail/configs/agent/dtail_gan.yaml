# DTAIL-GAN (shared/DESIGN.md §4.1). Keys are dtail.agents.DTAILGANConfig fields (documented
# there); anything not set here takes the dataclass default. Unknown keys are rejected.
name: dtail_gan
embedding_dim: 64
disc_input: state_action
lr: 3.0e-4
