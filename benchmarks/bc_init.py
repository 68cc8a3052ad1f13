"""Does an adversarial agent's training keep a BC-fitted policy? (The Adroit door.)

    DTAIL_CACHE=runs/cache python benchmarks/bc_init.py --agent dail --steps 16384
    DTAIL_CACHE=runs/cache python benchmarks/bc_init.py --agent dtail --steps 16384

`--agent dail`: DAIL-GAN on Door → Door (friction 4), the config of `dtail
experiment=dail_door_friction4` (`dail_agent`), scored on door-friction4; reads the 20 cached
door demonstrations of `dtail experiment=dail_door_friction4 seed=0` (run it first).
`--agent dtail`: DTAIL-GAN's source phase on the door, the config of `dtail
experiment=dtail_door_hammer` (`agent`), scored on the door; reads the 30 cached door
demonstrations of `dtail experiment=dtail_door_hammer seed=0`.

Both with the Adroit BC network (256-256 → 64 → 256, ReLU), the BC anchor (`ppo_bc_weight`),
log σ −2 and the core's BC pre-training (`anchor_pretrain_epochs`, linear rate): the policy
is pre-trained once and scored; then, for each variant (overrides of that config, `--variant
JSON` to name your own), the pre-trained policy is copied into a fresh agent, trained
`--steps` env steps and scored again. Scores: success and mean return over `--episodes`
deterministic episodes of the tuning base seed 50 (no reported run evaluates on it).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path
from typing import Any

import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from dtail.agents import DAILGAN, DTAILGAN
from dtail.cli import config_dir
from dtail.data import load_demos
from dtail.eval import evaluate

BC_INIT = {
    "ppo_bc_weight": 200.0,
    "log_std_init": -2.0,
    "anchor_pretrain_lr_schedule": "linear",
    "embedding_hidden": [256, 256],
    "generator_hidden": [256],
    "activation": "relu",
}
AGENTS: dict[str, dict[str, Any]] = {
    "dail": {
        "experiment": "dail_door_friction4",
        "node": "dail_agent",
        "demos": "door-adroit-seed0-n20.npz",
        "scored_on": "door-friction4",
        "extra": {"learner": "ppo", "learner_obs_norm": "expert"},
        "variants": [{}, {"ppo_bc_weight": 20.0}, {"lr": 3e-5}],
    },
    "dtail": {
        "experiment": "dtail_door_hammer",
        "node": "agent",
        "demos": "door-adroit-seed0-n30.npz",
        "scored_on": "door",
        "extra": {},
        "variants": [{}, {"contrastive_weight": 0.0}, {"lr": 3e-4}, {"target_kl": 0.001}],
    },
}


def agent_config(name: str, pretrain_epochs: int) -> dict[str, Any]:
    """The experiment's config of the agent, with the BC-initialization settings."""
    spec = AGENTS[name]
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        cfg = compose(config_name="config", overrides=[f"experiment={spec['experiment']}"])
    node = OmegaConf.to_container(cfg[spec["node"]], resolve=True)
    assert isinstance(node, dict)
    return {**node, **spec["extra"], **BC_INIT, "anchor_pretrain_epochs": pretrain_epochs}


def build(name: str, demos: Any, config: dict[str, Any]) -> DAILGAN | DTAILGAN:
    if name == "dail":
        return DAILGAN(
            {"name": "door"}, demos, {"name": "door-friction4"}, config=config, seed=0, verbose=0
        )
    return DTAILGAN({"name": "door"}, demos, config=config, seed=0, verbose=0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--agent", choices=sorted(AGENTS), default="dail")
    p.add_argument("--pretrain-epochs", type=int, default=1000)
    p.add_argument("--steps", type=int, default=16384, help="env steps per variant")
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument(
        "--variant", action="append", type=json.loads, help="a JSON dict of config overrides"
    )
    args = p.parse_args()
    torch.set_num_threads(1)
    spec = AGENTS[args.agent]
    cache = Path(os.environ.get("DTAIL_CACHE", Path.home() / ".cache" / "dtail"))
    demos = load_demos(cache / "demos" / spec["demos"])
    base = agent_config(args.agent, args.pretrain_epochs)

    def score(agent: DAILGAN | DTAILGAN) -> str:
        r = evaluate(agent, spec["scored_on"], n_episodes=args.episodes, seed=50)
        return f"{100 * r.success_rate:.0f} % | {r.mean_return:.1f}"

    t0 = time.perf_counter()
    ref = build(args.agent, demos, base)
    ref._pretrain_bc(0)
    print(
        f"{args.agent}: pre-trained ({args.pretrain_epochs} epochs, "
        f"{time.perf_counter() - t0:.0f} s) | {score(ref)}",
        flush=True,
    )
    weights = {
        k: v for k, v in ref.policy.state_dict().items() if "log_std" not in k and "critic" not in k
    }
    for variant in args.variant or spec["variants"]:
        agent = build(args.agent, demos, {**base, **variant})
        agent.policy.load_state_dict(weights, strict=False)
        agent.bc_pretrained = True
        agent.train(args.steps)
        print(f"{json.dumps(variant)} after {args.steps} steps | {score(agent)}", flush=True)


if __name__ == "__main__":
    main()
