"""The adversarial core the agents are thin files over: the task set (padding, masks,
normalization, demonstration buffers), the policy, the discriminators, rollouts, the
learners (PPO, TRPO), callbacks (evaluation, selection, TensorBoard), checkpoints, and the
base class whose iteration reads like the algorithm box."""

from dtail.agents.core.base import AdversarialAgent, AdversarialConfig, Counters, Phase
from dtail.agents.core.callbacks import SELECTIONS, demo_action_error, demo_state_distance
from dtail.agents.core.continual import ContinualAgent
from dtail.agents.core.discriminator import Discriminators, discriminator_step
from dtail.agents.core.learners import PPOStats, adam, ppo_update, trpo_update
from dtail.agents.core.networks import build_mlp, grow_linear_out, remap_linear_inputs
from dtail.agents.core.policy import Policy
from dtail.agents.core.rollout import Rollout, collect_rollout
from dtail.agents.core.tasks import TaskRef, TaskSet, TaskSlot, as_task_ref

__all__ = [
    "SELECTIONS",
    "AdversarialAgent",
    "AdversarialConfig",
    "ContinualAgent",
    "Counters",
    "Discriminators",
    "PPOStats",
    "Phase",
    "Policy",
    "Rollout",
    "TaskRef",
    "TaskSet",
    "TaskSlot",
    "adam",
    "as_task_ref",
    "build_mlp",
    "collect_rollout",
    "demo_action_error",
    "demo_state_distance",
    "discriminator_step",
    "grow_linear_out",
    "ppo_update",
    "remap_linear_inputs",
    "trpo_update",
]
