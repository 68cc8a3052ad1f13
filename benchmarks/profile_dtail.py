"""Where 10k DTAIL-GAN env steps spend their time, and env steps per second against SB3 PPO
with the same n_envs, n_steps, epochs and batch size (docs/benchmarks.md).

    python benchmarks/profile_dtail.py [--tasks pendulum window-open] [--steps 10000] [--repeats 3]
        [--env-workers 0 1]

DTAIL-GAN runs the chapter-5 settings (configs/experiment/dtail_pendulum_cartpole.yaml;
WindowOpen with its own discount) on demonstrations of the hand-written Pendulum controller
(tests/agents/controllers.py) or the scripted Meta-World expert; the timers wrap the parts
of one iteration of the core (`dtail.agents.core.base`): env stepping, the policy's
forward in rollouts, the discriminator update, the learned reward, GAE, PPO, the auxiliary
(contrastive) step, and the rest (Python glue, buffers, encoding). SB3 PPO learns the same
number of steps with n_envs, n_steps, n_epochs and batch_size equal to DTAIL-GAN's. The two
alternate over the repeats; medians are printed, with the ratio dtail / SB3 in env steps/s.

With ``--env-workers 0 1`` DTAIL-GAN is measured once per value: k worker processes step a
share of the envs while the main process steps the rest (`AdversarialConfig.env_workers`),
and SB3 is measured twice: with its default `DummyVecEnv` (one process) and with
`SubprocVecEnv` (one process per env, SB3's only multi-process option), each ratio
printed. Each process rolls out its own envs for the whole rollout (the policy's forward
included), so "env stepping" is then the main process's own envs, and the workers' forward
and the wait for them are in the rollout's rest.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "agents"))

SETTINGS = dict(
    n_envs=8,
    n_steps=200,
    lr=1e-3,
    batch_size=64,
    target_kl=0.005,
    ppo_bc_weight=20.0,
    disc_lr=1e-4,
    task_heads=True,
    eval_every=0,
    n_epochs=10,
)
GAMMA = {"pendulum": 0.9, "window-open": 0.99}


def _demos(task: str) -> Any:
    if task == "pendulum":
        from controllers import collect

        return collect("pendulum", 30, 0)
    from dtail.experts import collect_demos, scripted_expert

    return collect_demos(scripted_expert(task), task, n=5, seed=10_000, progress=False)


ENV_PART = "env stepping (this process's envs)"
FORWARD_PART = "policy forward (rollout)"
REST_PART = "rollout's rest (encoding; with workers: their forward, the wait)"


class _Timers:
    def __init__(self) -> None:
        self.t: dict[str, float] = defaultdict(float)
        self._wrapped: list[tuple[Any, str, Any]] = []

    def restore(self) -> None:
        """Puts back every attribute `wrap` replaced."""
        for obj, name, fn in reversed(self._wrapped):
            setattr(obj, name, fn)
        self._wrapped.clear()

    def wrap(self, obj: Any, name: str, label: str) -> None:
        fn = getattr(obj, name)
        self._wrapped.append((obj, name, fn))
        timers = self.t

        def timed(*a: Any, **k: Any) -> Any:
            t0 = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                timers[label] += time.perf_counter() - t0

        setattr(obj, name, timed)


def profile_dtail(
    task: str, demos: Any, steps: int, workers: int = 0
) -> tuple[dict[str, float], float]:
    from dtail.agents import DTAILGAN
    from dtail.agents.core import base, rollout

    config = {**SETTINGS, "gamma": GAMMA[task], "env_workers": workers}
    agent = DTAILGAN(task, demos, config=config, seed=0, verbose=0)
    timers = _Timers()
    timers.wrap(rollout, "step_envs", ENV_PART)
    timers.wrap(rollout, "reset_envs", ENV_PART)
    timers.wrap(base, "collect_rollout", "rollout")
    if workers == 0:  # a worker's forward runs in its own process, where no timer is
        timers.wrap(agent.policy, "act_with", FORWARD_PART)
    timers.wrap(agent, "_update_discriminator", "discriminator update")
    timers.wrap(agent, "_learned_reward", "learned reward")
    timers.wrap(base, "gae", "GAE (Rust)")
    timers.wrap(agent, "_update_policy", "PPO update")
    timers.wrap(agent, "_auxiliary_update", "contrastive / auxiliary step")
    agent._iterate(0, "source")  # warm-up (env creation, first allocations)
    timers.t.clear()
    t0 = time.perf_counter()
    done = 0
    while done < steps:
        agent._iterate(0, "source")
        done += SETTINGS["n_envs"] * SETTINGS["n_steps"]
    total = time.perf_counter() - t0
    timers.restore()
    parts = dict(timers.t)
    parts[REST_PART] = parts.pop("rollout") - parts[ENV_PART] - parts.get(FORWARD_PART, 0.0)
    parts["other (Python glue, buffers)"] = total - sum(parts.values())
    agent.close()
    scale = 10_000 / done
    return {k: v * scale for k, v in parts.items()}, done / total


def sb3_ppo(task: str, steps: int, subproc: bool = False) -> float:
    import functools

    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    from dtail.envs import make_env

    venv = make_vec_env(
        functools.partial(make_env, task),
        n_envs=SETTINGS["n_envs"],
        seed=0,
        vec_env_cls=SubprocVecEnv if subproc else DummyVecEnv,
    )
    model = PPO(
        "MlpPolicy",
        venv,
        n_steps=SETTINGS["n_steps"],
        batch_size=SETTINGS["batch_size"],
        n_epochs=SETTINGS["n_epochs"],
        gamma=GAMMA[task],
        target_kl=SETTINGS["target_kl"],
        learning_rate=SETTINGS["lr"],
        seed=0,
        device="cpu",
        verbose=0,
    )
    model.learn(SETTINGS["n_envs"] * SETTINGS["n_steps"])  # warm-up
    before = model.num_timesteps
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    elapsed = time.perf_counter() - t0
    venv.close()
    return (model.num_timesteps - before) / elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=["pendulum", "window-open"])
    parser.add_argument("--steps", type=int, default=10_000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument(
        "--env-workers",
        type=int,
        nargs="+",
        default=[0],
        help="DTAIL-GAN's env_workers, one measurement each (e.g. 0 1)",
    )
    args = parser.parse_args()
    # a measurement: ("dtail", env_workers) or ("sb3", subproc)
    ours = [("dtail", w) for w in args.env_workers]
    sb3 = [("sb3", False)] + ([("sb3", True)] if any(args.env_workers) else [])
    labels = {("sb3", False): "SB3 PPO", ("sb3", True): "SB3 PPO, SubprocVecEnv"}
    labels.update({k: f"DTAIL-GAN, env_workers {k[1]}" for k in ours})
    torch.set_num_threads(1)
    for task in args.tasks:
        demos = _demos(task)
        parts_runs: dict[tuple, list[dict[str, float]]] = {k: [] for k in ours}
        rates: dict[tuple, list[float]] = {k: [] for k in ours + sb3}
        for r in range(args.repeats):
            order = ours + sb3
            for who in order if r % 2 == 0 else order[::-1]:
                kind, arg = who
                if kind == "dtail":
                    parts, rate = profile_dtail(task, demos, args.steps, arg)
                    parts_runs[who].append(parts)
                else:
                    rate = sb3_ppo(task, args.steps, arg)
                rates[who].append(rate)
        for who in ours:
            runs = parts_runs[who]
            med = {k: statistics.median(p[k] for p in runs) for k in runs[0]}
            total = sum(med.values())
            print(
                f"\n{task}: where 10k DTAIL-GAN env steps go, env_workers {who[1]} "
                f"(median of {args.repeats})"
            )
            for k, v in sorted(med.items(), key=lambda kv: -kv[1]):
                print(f"  {k:<64} {v:7.2f} s  {100 * v / total:5.1f} %")
        median = {k: statistics.median(v) for k, v in rates.items()}
        print(f"\n{task}: env steps / s (median; runs)")
        for who, runs in rates.items():
            print(f"  {labels[who]:<32} {median[who]:7,.0f}  {[round(x) for x in runs]}")
        for who in ours:
            ratios = ", ".join(f"{median[who] / median[k]:.2f}x {labels[k]}" for k in sb3)
            print(f"  ratio, {labels[who]}: {ratios}")
    print(f"\nload average: {Path('/proc/loadavg').read_text().split()[:3]}")


if __name__ == "__main__":
    main()
