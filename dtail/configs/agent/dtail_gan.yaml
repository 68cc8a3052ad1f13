# DTAIL-GAN (shared/DESIGN.md §4.1). The typed schema is dtail.agents.DTAILGANConfig: every
# field, its default and its docstring live there; set any of them here or on the command
# line (e.g. agent.disc_input=action). Values of the wrong type are rejected.
defaults:
  - dtail_gan_schema
  - _self_
