"""How BC's settings for the Adroit tasks (`dtail/configs/baseline/bc_adroit.yaml`) were
chosen: BC fitted with several settings on one cached collection, each scored on
deterministic episodes of a *tuning* base seed (50 by default, whose episode seeds
1,500,000 + i no reported run evaluates on; the reported seeds are 0-2).

    DTAIL_CACHE=runs/cache python benchmarks/bc_adroit_settings.py door door-adroit-seed0-n30.npz
    DTAIL_CACHE=runs/cache python benchmarks/bc_adroit_settings.py hammer \
        hammer-adroit-seed1-n15.npz --settings adroit

Run `dtail experiment=tail_door_hammer` (or `dtail experiment=collect ...`) first to make
the collections. Prints one line per (setting, training seed): the final BC loss on all the
demonstrations, the fit's wall time, success and mean return.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path
from typing import Any

import torch
import yaml

from dtail.baselines import BC
from dtail.data import load_demos
from dtail.eval import evaluate

_ADROIT = Path(__file__).resolve().parents[1] / "dtail/configs/baseline/bc_adroit.yaml"
_WIDE = {"embedding_hidden": [256, 256], "generator_hidden": [256], "activation": "relu"}

SETTINGS: dict[str, tuple[int, dict[str, Any]]] = {
    "default": (200, {}),  # the agents' 64-64 tanh network, constant rate 1e-3
    "default-1000-linear": (1000, {"lr_schedule": "linear"}),
    "wide-1000-3e-4": (1000, {**_WIDE, "lr": 3e-4}),
    "wide-300-linear": (300, {**_WIDE, "lr_schedule": "linear"}),
    "adroit": (0, {}),  # configs/baseline/bc_adroit.yaml, read below
}


def adroit_bc_settings() -> tuple[int, dict[str, Any]]:
    """(epochs, BCConfig overrides) of the Adroit experiments' BC rows (bc_adroit.yaml)."""
    node = yaml.safe_load(_ADROIT.read_text())
    return int(node["epochs"]), dict(node["config"])


def _setting(name: str) -> tuple[int, dict[str, Any]]:
    return adroit_bc_settings() if name == "adroit" else SETTINGS[name]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("task", help="door, hammer, door-friction4 or hammer-mass1")
    p.add_argument("demos", help="a collection's file name under $DTAIL_CACHE/demos, or a path")
    p.add_argument("--settings", nargs="+", default=list(SETTINGS), choices=list(SETTINGS))
    p.add_argument("--train-seeds", nargs="+", type=int, default=[0, 1])
    p.add_argument("--episodes", type=int, default=30)
    p.add_argument("--eval-seed", type=int, default=50)
    args = p.parse_args()
    torch.set_num_threads(1)
    path = Path(args.demos)
    if not path.exists():
        cache = Path(os.environ.get("DTAIL_CACHE", Path.home() / ".cache" / "dtail"))
        path = cache / "demos" / args.demos
    demos = load_demos(path)
    print(f"{args.task}: {len(demos)} demonstrations from {path}")
    print("setting | train seed | epochs | BC loss | fit s | success | mean return")
    for name in args.settings:
        epochs, config = _setting(name)
        for seed in args.train_seeds:
            t0 = time.perf_counter()
            bc = BC(args.task, demos, config=config, seed=seed).train(epochs)
            fit = time.perf_counter() - t0
            r = evaluate(bc, args.task, n_episodes=args.episodes, seed=args.eval_seed)
            print(
                f"{name} | {seed} | {epochs} | {bc.loss():.4f} | {fit:.0f} | "
                f"{100 * r.success_rate:.0f} % | {r.mean_return:.1f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
