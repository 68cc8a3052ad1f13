"""The `imitation` side of ``benchmarks/gail_vs_imitation.py``; runs in its own venv.

imitation 1.0.x pins gymnasium ~0.29 and stable-baselines3 ~2.2, older than dtail's, so this
file imports neither dtail nor anything of the main venv: only numpy, gymnasium,
stable-baselines3, torch and imitation of ``benchmarks/.venv-imitation`` (created by the command
in the docstring of ``gail_vs_imitation.py``). The parent script writes the demonstrations as
plain arrays (``--demos``) and reads back the JSON this script writes (``--out``).

What it runs: imitation's ``GAIL`` with an SB3 ``PPO`` ``MlpPolicy`` generator and a
``BasicRewardNet`` (``RunningNorm`` on its inputs) as discriminator, with the settings of
imitation's documented GAIL example (docs/algorithms/gail.rst: demo_batch_size 1024,
gen_replay_buffer_capacity 512, n_disc_updates_per_round 8, 8 envs, PPO batch_size 64,
ent_coef 0.0, learning_rate 4e-4, gamma 0.95, n_epochs 5), except

- PPO ``n_steps`` = 1024 (the example uses SB3's default 2048): one GAIL round is
  ``n_envs * n_steps`` env steps and ``GAIL.train(n)`` runs ``n // round`` rounds, so 8 x 1024
  makes one ``train(8192)`` chunk exactly one round;
- ``allow_variable_horizon=True``: CartPole-v1 episodes end when the pole falls, which
  imitation refuses by default (its own ``cartpole`` named config sets the same flag).

Training runs in chunks of ``--chunk`` env steps; after each chunk the deterministic policy is
evaluated on ``--eval-episodes`` episodes of a fresh plain gymnasium env, episode i reset with
seed ``--eval-seed + i``, judged by dtail's success rule (DESIGN §3). The recorded wall time
is the time spent inside ``GAIL.train`` only (evaluation and setup are timed apart).

Usage (normally called by gail_vs_imitation.py)::

    benchmarks/.venv-imitation/bin/python benchmarks/_imitation_side.py \\
        --demos runs/cache/bench/pendulum_arrays.npz --env pendulum --seed 0 \\
        --max-steps 400000 --out /tmp/imitation_pendulum_0.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

# tqdm (imitation prints a "round" bar per train() call) reads its defaults from TQDM_* vars.
os.environ.setdefault("TQDM_DISABLE", "1")

import gymnasium as gym
import numpy as np

#: dtail name -> (gymnasium id, horizon); the same envs as dtail's registry entries.
ENVS: dict[str, tuple[str, int]] = {
    "pendulum": ("Pendulum-v1", 200),
    "cartpole": ("CartPole-v1", 500),
}


def episode_success(env_name: str, cos_run: int, steps: int) -> bool:
    """dtail's success rules (DESIGN §3), from the two counters an episode keeps.

    pendulum: cos θ (obs[0]) > 0.9 after each of the last 50 steps (``cos_run`` is the
    length of the current run of such steps); cartpole: the episode reached 500 steps.
    """
    if env_name == "pendulum":
        return cos_run >= 50
    if env_name == "cartpole":
        return steps >= 500
    raise ValueError(f"unknown env {env_name!r}")


def load_trajectories(path: Path, discrete: bool) -> list[Any]:
    """The demonstrations in ``path`` (written by gail_vs_imitation.py) as imitation
    ``Trajectory`` objects: keys ``obs_<i>`` (T+1, d) float32, ``acts_<i>`` (T, d_a) float32
    or (T,) int64, and ``terminal`` (n,) bool."""
    from imitation.data.types import Trajectory

    with np.load(path) as data:
        terminal = data["terminal"]
        trajs = []
        for i in range(len(terminal)):
            obs = np.asarray(data[f"obs_{i}"], dtype=np.float32)
            acts = np.asarray(data[f"acts_{i}"])
            acts = acts.astype(np.int64) if discrete else acts.astype(np.float32)
            trajs.append(Trajectory(obs=obs, acts=acts, infos=None, terminal=bool(terminal[i])))
    return trajs


def evaluate(
    policy: Any, env_name: str, seeds: list[int]
) -> tuple[float, float, list[bool], float]:
    """Deterministic episodes of the plain gymnasium env, episode i reset with ``seeds[i]``.

    Returns:
        (success rate, mean return, per-episode success, wall seconds).
    """
    env_id, horizon = ENVS[env_name]
    env = gym.make(env_id, max_episode_steps=horizon)
    start = time.perf_counter()
    successes: list[bool] = []
    returns: list[float] = []
    try:
        discrete = isinstance(env.action_space, gym.spaces.Discrete)
        for s in seeds:
            obs, _ = env.reset(seed=s)
            total, steps, cos_run, done = 0.0, 0, 0, False
            while not done:
                action, _ = policy.predict(obs, deterministic=True)
                act: Any = (
                    int(np.asarray(action).reshape(()))
                    if discrete
                    else (np.asarray(action, dtype=np.float32).reshape(env.action_space.shape))
                )
                obs, reward, terminated, truncated, _ = env.step(act)
                total += float(reward)
                steps += 1
                cos_run = cos_run + 1 if float(obs[0]) > 0.9 else 0
                done = bool(terminated or truncated)
            successes.append(episode_success(env_name, cos_run, steps))
            returns.append(total)
    finally:
        env.close()
    return (
        float(np.mean(successes)),
        float(np.mean(returns)),
        successes,
        time.perf_counter() - start,
    )


def versions() -> dict[str, str]:
    """Versions of the libraries this side runs on."""
    import imitation
    import stable_baselines3
    import torch

    return {
        "python": platform.python_version(),
        "imitation": imitation.__version__,
        "stable_baselines3": stable_baselines3.__version__,
        "gymnasium": gym.__version__,
        "torch": torch.__version__,
        "numpy": np.__version__,
    }


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Build imitation's GAIL, train it chunk by chunk, evaluate after each chunk."""
    import torch

    torch.set_num_threads(args.torch_threads)
    from imitation.algorithms.adversarial.gail import GAIL
    from imitation.rewards.reward_nets import BasicRewardNet
    from imitation.util import logger as imit_logger
    from imitation.util.networks import RunningNorm
    from stable_baselines3 import PPO
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import DummyVecEnv

    env_id, horizon = ENVS[args.env]
    round_steps = args.n_envs * args.n_steps
    if args.chunk % round_steps:
        raise SystemExit(
            f"--chunk {args.chunk} must be a multiple of n_envs * n_steps = {round_steps} "
            "(one GAIL round)"
        )
    eval_seeds = [args.eval_seed + i for i in range(args.eval_episodes)]
    config = {
        "n_envs": args.n_envs,
        "ppo": {
            "policy": "MlpPolicy",
            "n_steps": args.n_steps,
            "batch_size": 64,
            "ent_coef": 0.0,
            "learning_rate": 4e-4,
            "gamma": 0.95,
            "n_epochs": 5,
        },
        "gail": {
            "demo_batch_size": args.demo_batch_size,
            "gen_replay_buffer_capacity": 512,
            "n_disc_updates_per_round": 8,
            "allow_variable_horizon": True,
        },
        "reward_net": "BasicRewardNet(normalize_input_layer=RunningNorm)",
        "chunk": args.chunk,
        "torch_threads": args.torch_threads,
    }

    t_setup = time.perf_counter()
    probe = gym.make(env_id)
    discrete = isinstance(probe.action_space, gym.spaces.Discrete)
    probe.close()
    demos = load_trajectories(Path(args.demos), discrete)
    n_transitions = int(sum(len(t) for t in demos))
    # imitation's data loader needs at least one full batch of demo transitions
    config["gail"]["demo_batch_size"] = min(args.demo_batch_size, n_transitions)

    def make_env() -> gym.Env[Any, Any]:
        return Monitor(gym.make(env_id, max_episode_steps=horizon))

    venv = DummyVecEnv([make_env] * args.n_envs)
    venv.seed(args.seed)  # sub-env i: seed + i at the first reset, as dtail's vector envs
    learner = PPO(env=venv, seed=args.seed, device="cpu", verbose=0, **config["ppo"])
    reward_net = BasicRewardNet(
        observation_space=venv.observation_space,
        action_space=venv.action_space,
        normalize_input_layer=RunningNorm,
    )
    log_dir = tempfile.mkdtemp(prefix="imitation-bench-")
    trainer = GAIL(
        demonstrations=demos,
        venv=venv,
        gen_algo=learner,
        reward_net=reward_net,
        custom_logger=imit_logger.configure(log_dir, format_strs=[]),
        log_dir=log_dir,
        **config["gail"],
    )
    setup_s = time.perf_counter() - t_setup

    evals: list[dict[str, Any]] = []
    train_s = 0.0
    first_95: int | None = None
    while learner.num_timesteps < args.max_steps:
        t0 = time.perf_counter()
        trainer.train(args.chunk)
        train_s += time.perf_counter() - t0
        rate, ret, per_episode, eval_s = evaluate(learner, args.env, eval_seeds)
        evals.append(
            {
                "env_steps": int(learner.num_timesteps),
                "train_wall_s": train_s,
                "success_rate": rate,
                "mean_return": ret,
                "eval_wall_s": eval_s,
                "episode_success": per_episode,
            }
        )
        print(
            f"[imitation {args.env} seed {args.seed}] {learner.num_timesteps:>7} steps "
            f"{train_s:8.1f} s  success {rate:.2f}  return {ret:8.1f}  (eval {eval_s:.1f} s)",
            file=sys.stderr,
            flush=True,
        )
        if rate >= 0.95 and first_95 is None:
            first_95 = len(evals) - 1
            if args.stop_after_first:
                break
    venv.close()
    return {
        "library": "imitation",
        "env": args.env,
        "gym_id": env_id,
        "seed": args.seed,
        "n_demos": len(demos),
        "demo_transitions": n_transitions,
        "max_steps": args.max_steps,
        "eval_seeds": [eval_seeds[0], eval_seeds[-1]],
        "setup_s": setup_s,
        "config": config,
        "versions": versions(),
        "evals": evals,
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demos", required=True, help="npz of plain demonstration arrays")
    parser.add_argument("--env", required=True, choices=sorted(ENVS))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--max-steps", type=int, required=True)
    parser.add_argument("--chunk", type=int, default=8192)
    parser.add_argument("--n-envs", type=int, default=8)
    parser.add_argument("--n-steps", type=int, default=1024)
    parser.add_argument(
        "--demo-batch-size", type=int, default=1024, help="capped at the demo transitions"
    )
    parser.add_argument("--eval-episodes", type=int, default=20)
    parser.add_argument("--eval-seed", type=int, default=1_000_000)
    parser.add_argument("--stop-after-first", action="store_true")
    parser.add_argument("--torch-threads", type=int, default=1)
    parser.add_argument("--out", required=True, help="JSON file to write")
    args = parser.parse_args(argv)
    result = run(args)
    out = Path(args.out)
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_text(json.dumps(result, indent=1))
    tmp.replace(out)


if __name__ == "__main__":
    main()
