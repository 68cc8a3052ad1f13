"""Experts and demonstration collection.

- `train_expert` / `load_expert`: SB3 PPO, sb3-contrib TRPO or SB3 SAC on the true env
  reward, with tuned per-task settings (``dtail/configs/expert/tuned/<algo>.yaml``);
- `scripted_expert`: Meta-World's shipped scripted policies;
- `mpc_expert` / `MPPIExpert`: sampling-based MPC over copies of the MuJoCo state (door,
  hammer);
- `adroit_expert` / `AdroitDoorExpert` / `AdroitHammerExpert`: a scripted phase controller
  for the Adroit door, a reference-replay expert for the hammer;
- `collect_demos` → `dtail.data.Demonstrations`; `evaluate_expert` (DESIGN §3 protocol).

Heavy dependencies (SB3, torch, Meta-World, MuJoCo) load when these functions run.
See docs/experts.md.
"""

from dtail.experts.adroit import AdroitDoorExpert, adroit_expert, adroit_settings, adroit_tasks
from dtail.experts.adroit_hammer import AdroitHammerExpert, hammer_references
from dtail.experts.collect import (
    CollectStats,
    EnvAttached,
    Expert,
    collect_demos,
    collect_with_stats,
    evaluate_expert,
    expert_kind,
)
from dtail.experts.mpc import (
    DoorReward,
    HammerReward,
    MPPIConfig,
    MPPIExpert,
    TaskReward,
    mpc_expert,
    mpc_settings,
    mpc_tasks,
)
from dtail.experts.scripted import ScriptedExpert, scripted_expert, scripted_tasks
from dtail.experts.settings import RL_ALGOS, TunedSettings, tuned_settings
from dtail.experts.training import (
    load_expert,
    save_expert,
    train_expert,
    training_settings,
    vecnormalize_path,
)

__all__ = [
    "RL_ALGOS",
    "AdroitDoorExpert",
    "AdroitHammerExpert",
    "CollectStats",
    "DoorReward",
    "EnvAttached",
    "Expert",
    "HammerReward",
    "MPPIConfig",
    "MPPIExpert",
    "ScriptedExpert",
    "TaskReward",
    "TunedSettings",
    "adroit_expert",
    "adroit_settings",
    "adroit_tasks",
    "collect_demos",
    "collect_with_stats",
    "evaluate_expert",
    "expert_kind",
    "hammer_references",
    "load_expert",
    "mpc_expert",
    "mpc_settings",
    "mpc_tasks",
    "save_expert",
    "scripted_expert",
    "scripted_tasks",
    "train_expert",
    "training_settings",
    "tuned_settings",
    "vecnormalize_path",
]
