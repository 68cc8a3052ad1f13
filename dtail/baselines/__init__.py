"""Baselines the agents are judged against (DESIGN.md §4.3).

- `BC`: behaviour cloning on the agents' policy network (per task, sequentially
  fine-tuned, or jointly on several tasks' demonstrations);
- `BCER`: BC trained on a sequence of tasks with experience replay of the earlier tasks'
  demonstrations in every minibatch (LIBERO's ER; per-task heads);
- `train_rl`: PPO (SB3) or TRPO (sb3-contrib) on a task's true reward (the upper bounds);
- `PPOFineTune`: PPO trained on a source task with the true reward, then fine-tuned on a
  target task (one model over zero-padded spaces, weights and optimizer state carried over);
- `train_ppo`: PPO on the true reward of one task (the upper-bound row);
- `NFQI`: neural fitted Q iteration on a task's true reward (discretized Box actions);
- `NFQITATL`: NFQI on a source task, then Target-Apprentice transfer (a learnt inter-task
  state mapping and dynamics models guiding NFQI on the target's true reward);
- `GAMAPA`, `GAMAConfig`: GAMA-PA (Kim et al. 2020), state and action maps between two
  domains by adversarial MDP alignment on an alignment task set, then the expert-domain BC
  policy run through them, zero-shot (`dtail.baselines.alignment_tasks`: the task sets);
- `PaddedTaskEnv`, `padded_spaces`, `make_padded_vec_env`, `pad_observation`,
  `native_action`: the zero-padding that lets one SB3 model act in tasks of different sizes.

See docs/baselines.md.
"""

from dtail.baselines.bc import BC, BCConfig
from dtail.baselines.bc_er import BCER
from dtail.baselines.finetune import PhaseRecord, PPOFineTune
from dtail.baselines.gama import GAMAPA, GAMAConfig
from dtail.baselines.nfqi import NFQI, NFQIConfig
from dtail.baselines.padding import (
    PaddedTaskEnv,
    make_padded_vec_env,
    native_action,
    pad_observation,
    padded_spaces,
)
from dtail.baselines.ppo import train_ppo
from dtail.baselines.rl import RL_ALGOS, train_rl
from dtail.baselines.ta_tl import NFQITATL, TATLConfig

__all__ = [
    "BC",
    "BCER",
    "GAMAPA",
    "NFQI",
    "NFQITATL",
    "RL_ALGOS",
    "BCConfig",
    "GAMAConfig",
    "NFQIConfig",
    "PPOFineTune",
    "PaddedTaskEnv",
    "PhaseRecord",
    "TATLConfig",
    "make_padded_vec_env",
    "native_action",
    "pad_observation",
    "padded_spaces",
    "train_ppo",
    "train_rl",
]
