"""Baselines the agents are judged against (DESIGN.md §4.3).

- `PPOFineTune`: PPO trained on a source task with the true reward, then fine-tuned on a
  target task (one model over zero-padded spaces, weights and optimizer state carried over);
- `train_ppo`: PPO on the true reward of one task (the upper-bound row);
- `PaddedTaskEnv`, `padded_spaces`, `make_padded_vec_env`, `pad_observation`,
  `native_action`: the zero-padding that lets one SB3 model act in tasks of different sizes.

See docs/baselines.md.
"""

from dtail.baselines.finetune import PhaseRecord, PPOFineTune
from dtail.baselines.padding import (
    PaddedTaskEnv,
    make_padded_vec_env,
    native_action,
    pad_observation,
    padded_spaces,
)
from dtail.baselines.ppo import train_ppo

__all__ = [
    "PPOFineTune",
    "PaddedTaskEnv",
    "PhaseRecord",
    "make_padded_vec_env",
    "native_action",
    "pad_observation",
    "padded_spaces",
    "train_ppo",
]
