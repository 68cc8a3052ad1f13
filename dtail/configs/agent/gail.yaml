# GAIL (dtail.agents.GAILConfig): D on (s, a), softplus reward, PPO (learner: trpo selectable).
defaults:
  - gail_schema
  - _self_
