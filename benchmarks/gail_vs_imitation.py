"""dtail's GAIL against the `imitation` library's GAIL, side by side, on the same demonstrations.

For each env (``pendulum``: Pendulum-v1, Box(1), 200 steps; ``cartpole``: CartPole-v1,
Discrete(2), 500 steps) and each seed, both learners get the same demonstrations and seed,
are evaluated every 8192 env steps on 20 deterministic episodes (episode i reset with seed
1_000_000 + i, disjoint from every training seed; dtail's ``eval_seed(0, i)``) judged by
dtail's success rules (DESIGN §3), and the script prints, per env and library:

- the env steps and the training wall time (evaluation and setup excluded, on both sides) to
  the first evaluation with ≥ 95 % success;
- how many later evaluations fell below 90 % (training goes on to ``--max-steps`` so that
  collapses are counted; ``--stop-after-first`` stops at the first ≥ 95 % for a quick run);
- the ratio dtail wall / imitation wall to 95 % (goal ≤ 0.5).

With several seeds the printed numbers are medians over the seeds (a seed that never reaches
95 % counts as infinitely slow; the ratio is that of the two medians); every evaluation of
every run goes to the JSON file named by ``--out``.

Demonstrations: a PPO expert per env (``dtail.experts.train_expert(env, algo="ppo",
seed=--demo-seed)``) and ``--n-demos`` successful episodes of it (``collect_demos(...,
seed=10_000 + --demo-seed)``, the collection seeds of docs/experts.md, disjoint from the
learners' env seeds), cached with ``dtail.data.save_demos`` under ``--cache``, and exported as
plain arrays (``obs_<i>``, ``acts_<i>``, ``terminal``) for the imitation side. The same set
serves every learner seed. dtail's ``pendulum`` / ``cartpole`` are gymnasium's Pendulum-v1 /
CartPole-v1 unchanged (dtail.envs.registry); their observations from gymnasium 1.4 and 0.29
were checked equal step for step under the same seeds and actions.

The two sides:

- dtail: ``dtail.agents.GAIL(env, demos, config=--dtail-config, seed=seed)`` trained with
  ``train(max_steps, callback=...)``; the callback evaluates with ``dtail.eval.evaluate``
  each time ``agent.env_steps`` has crossed another multiple of 8192, with the clock stopped.
- imitation: ``benchmarks/_imitation_side.py`` run by ``--imitation-python`` in its own venv
  (imitation 1.0.x pins gymnasium ~0.29 and stable-baselines3 ~2.2, older than dtail's):
  imitation's GAIL, SB3 PPO generator, ``BasicRewardNet`` + ``RunningNorm``, the settings of
  imitation's documented GAIL example (see that file), trained by ``GAIL.train(8192)`` chunks.

Both sides train on one torch thread (``--torch-threads``), one run at a time. ``--max-steps``
is rounded up to a multiple of 8192 so that both sides end on the same evaluation.

Set up the imitation venv once (about 6 GB: pip resolves imitation 1.0.1, gymnasium 0.29.1,
stable-baselines3 2.2.1 and a CUDA build of torch; the repository's .gitignore covers
``.venv/`` only, so the venv gets a ``.gitignore`` of its own, as Python 3.13's venv does)::

    python3 -m venv benchmarks/.venv-imitation &&
        echo '*' > benchmarks/.venv-imitation/.gitignore &&
        benchmarks/.venv-imitation/bin/pip install "imitation>=1.0,<1.1"

Run (from the repository root, with the main venv)::

    .venv/bin/python benchmarks/gail_vs_imitation.py --out runs/bench/gail_vs_imitation.json
    .venv/bin/python benchmarks/gail_vs_imitation.py --only imitation --envs cartpole \\
        --seeds 0 1 2 --out runs/bench/imitation_cartpole.json
    .venv/bin/python benchmarks/gail_vs_imitation.py --stop-after-first --out /tmp/quick.json \\
        --dtail-config '{"lr": 3e-4}'
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from dtail.data import Demonstrations

ROOT = Path(__file__).resolve().parents[1]
IMITATION_SIDE = Path(__file__).resolve().with_name("_imitation_side.py")
DEFAULT_IMITATION_PYTHON = Path("benchmarks/.venv-imitation/bin/python")
VENV_COMMAND = (
    "python3 -m venv benchmarks/.venv-imitation && echo '*' > benchmarks/.venv-imitation/"
    '.gitignore && benchmarks/.venv-imitation/bin/pip install "imitation>=1.0,<1.1"'
)

#: env -> default --max-steps
DEFAULT_MAX_STEPS: dict[str, int] = {"pendulum": 400_000, "cartpole": 200_000}
EVAL_EVERY = 8192
EVAL_EPISODES = 20
#: evaluation base seed of `dtail.eval.evaluate`: episode i is reset with 1_000_000 + i
EVAL_BASE_SEED = 0
#: demonstrations are collected from seed DEMO_SEED_OFFSET + --demo-seed (docs/experts.md)
DEMO_SEED_OFFSET = 10_000
SUCCESS = 0.95
DIP = 0.90
GOAL_RATIO = 0.5
LIBRARIES = ("dtail", "imitation")


# ------------------------------------------------------------------------------ demonstrations


def demo_paths(cache: Path, env: str, n: int, demo_seed: int) -> tuple[Path, Path, Path]:
    """(dtail demonstrations file, plain-array export, expert zip) in the cache."""
    stem = f"{env}_ppo-seed{demo_seed}_n{n}"
    return (
        cache / f"{stem}.npz",
        cache / f"{stem}_arrays.npz",
        cache / f"{env}_ppo-seed{demo_seed}_expert.zip",
    )


def export_arrays(demos: Demonstrations, path: Path) -> None:
    """The demonstrations as plain numpy arrays for the imitation side: ``obs_<i>`` (T+1, d)
    float32, ``acts_<i>`` (T, d_a) float32 or (T,) int64, ``terminal`` (n,) bool."""
    arrays: dict[str, np.ndarray] = {}
    for i, traj in enumerate(demos):
        arrays[f"obs_{i}"] = np.asarray(traj.obs, dtype=np.float32)
        acts = np.asarray(traj.acts)
        arrays[f"acts_{i}"] = acts.astype(np.int64 if acts.dtype.kind in "iu" else np.float32)
    arrays["terminal"] = np.asarray([bool(t.terminal) for t in demos], dtype=bool)
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez(tmp, **arrays)  # type: ignore[arg-type]
    tmp.replace(path)


def get_demos(
    env: str, n: int, demo_seed: int, cache: Path
) -> tuple[Demonstrations, Path, dict[str, Any]]:
    """The cached demonstrations of ``env`` (made on a miss) and their plain-array export."""
    from dtail.data import load_demos, save_demos

    demos_path, arrays_path, expert_path = demo_paths(cache, env, n, demo_seed)
    info: dict[str, Any] = {
        "file": str(demos_path),
        "arrays": str(arrays_path),
        "expert": "ppo",
        "expert_seed": demo_seed,
        "collect_seed": DEMO_SEED_OFFSET + demo_seed,
        "n": n,
    }
    if demos_path.is_file():
        demos = load_demos(demos_path)
        info["cached"] = True
    else:
        from dtail.experts import collect_demos, train_expert

        cache.mkdir(parents=True, exist_ok=True)
        log(f"[demos {env}] training a PPO expert (seed {demo_seed}) ...")
        t0 = time.perf_counter()
        expert = train_expert(
            env, algo="ppo", seed=demo_seed, save_path=expert_path, progress_bar=False
        )
        info["expert_train_s"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        demos = collect_demos(expert, env, n=n, seed=DEMO_SEED_OFFSET + demo_seed, progress=False)
        info["collect_s"] = time.perf_counter() - t0
        save_demos(demos, demos_path)
        info["cached"] = False
        log(
            f"[demos {env}] expert {info['expert_train_s']:.0f} s, {n} demos "
            f"{info['collect_s']:.1f} s -> {demos_path}"
        )
    if not arrays_path.is_file() or arrays_path.stat().st_mtime < demos_path.stat().st_mtime:
        export_arrays(demos, arrays_path)
    info["transitions"] = int(sum(len(t.acts) for t in demos))
    info["mean_return"] = float(np.mean(demos.returns))
    info["success_rate"] = float(demos.success_rate)
    return demos, arrays_path, info


# ------------------------------------------------------------------------------ the two sides


def log(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def check_dtail_gail() -> None:
    """Fail early, with what to do, when dtail's GAIL is not there yet."""
    try:
        from dtail.agents import GAIL  # noqa: F401
    except ImportError as e:
        raise SystemExit(
            f"dtail.agents.GAIL is not available ({e}); run the imitation side alone with "
            "--only imitation"
        ) from e


def _jsonable(value: Any) -> Any:
    return json.loads(json.dumps(value, default=str))


def _config_dict(config: Any) -> Any:
    if config is None:
        return None
    to_dict = getattr(config, "to_dict", None)
    if callable(to_dict):
        return _jsonable(to_dict())
    if dataclasses.is_dataclass(config) and not isinstance(config, type):
        return _jsonable(dataclasses.asdict(config))
    return _jsonable(config)


def run_dtail(
    env: str,
    demos: Demonstrations,
    seed: int,
    max_steps: int,
    *,
    config: dict[str, Any] | None,
    stop_after_first: bool,
    torch_threads: int,
) -> dict[str, Any]:
    """dtail's GAIL, evaluated (clock stopped) each time env_steps crosses a multiple of 8192."""
    import torch

    from dtail.agents import GAIL
    from dtail.eval import evaluate

    torch.set_num_threads(torch_threads)
    t0 = time.perf_counter()
    agent = GAIL(env, demos, config=config, seed=seed, verbose=0)
    setup_s = time.perf_counter() - t0

    evals: list[dict[str, Any]] = []
    clock = {"train_s": 0.0, "resumed": 0.0, "next_eval": EVAL_EVERY}

    def callback(agent: Any, stats: dict[str, float]) -> bool:
        now = time.perf_counter()
        clock["train_s"] += now - clock["resumed"]
        steps = int(agent.env_steps)
        keep_going = True
        if steps >= clock["next_eval"]:
            res = evaluate(agent, env, n_episodes=EVAL_EPISODES, seed=EVAL_BASE_SEED)
            evals.append(
                {
                    "env_steps": steps,
                    "train_wall_s": clock["train_s"],
                    "success_rate": float(res.success_rate),
                    "mean_return": float(res.mean_return),
                    "eval_wall_s": float(res.wall_time_s),
                    "episode_success": [bool(s) for s in res.successes],
                }
            )
            log(
                f"[dtail {env} seed {seed}] {steps:>7} steps {clock['train_s']:8.1f} s  "
                f"success {res.success_rate:.2f}  return {res.mean_return:8.1f}  "
                f"(eval {res.wall_time_s:.1f} s)"
            )
            clock["next_eval"] = (steps // EVAL_EVERY + 1) * EVAL_EVERY
            if stop_after_first and res.success_rate >= SUCCESS:
                keep_going = False
        clock["resumed"] = time.perf_counter()
        return keep_going

    clock["resumed"] = time.perf_counter()
    agent.train(max_steps, callback=callback)
    import dtail

    return {
        "library": "dtail",
        "env": env,
        "seed": seed,
        "max_steps": max_steps,
        "setup_s": setup_s,
        "config": _config_dict(getattr(agent, "config", config)),
        "versions": dtail_versions(),
        "dtail_version": getattr(dtail, "__version__", None),
        "evals": evals,
    }


def run_imitation(
    python: Path,
    env: str,
    arrays: Path,
    seed: int,
    max_steps: int,
    *,
    stop_after_first: bool,
    torch_threads: int,
    workdir: Path,
) -> dict[str, Any]:
    """imitation's GAIL in its own venv (``_imitation_side.py``); returns its JSON."""
    from dtail.eval.seeds import eval_seed

    out = workdir / f"imitation_{env}_{seed}.json"
    cmd = [
        str(python),
        str(IMITATION_SIDE),
        "--demos",
        str(arrays),
        "--env",
        env,
        "--seed",
        str(seed),
        "--max-steps",
        str(max_steps),
        "--chunk",
        str(EVAL_EVERY),
        "--eval-episodes",
        str(EVAL_EPISODES),
        "--eval-seed",
        str(eval_seed(EVAL_BASE_SEED, 0)),
        "--torch-threads",
        str(torch_threads),
        "--out",
        str(out),
    ]
    if stop_after_first:
        cmd.append("--stop-after-first")
    env_vars = dict(os.environ, OMP_NUM_THREADS=str(torch_threads), TQDM_DISABLE="1")
    env_vars.pop("PYTHONPATH", None)  # nothing of the main venv may leak into the other one
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env_vars, cwd=ROOT)
    result: dict[str, Any] = json.loads(out.read_text())
    result["process_wall_s"] = time.perf_counter() - t0
    return result


def dtail_versions() -> dict[str, str]:
    import gymnasium
    import stable_baselines3
    import torch

    import dtail

    return {
        "python": platform.python_version(),
        "dtail": str(getattr(dtail, "__version__", "?")),
        "stable_baselines3": stable_baselines3.__version__,
        "gymnasium": gymnasium.__version__,
        "torch": torch.__version__,
        "numpy": np.__version__,
    }


# ----------------------------------------------------------------------------------- summary


def summarize(evals: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """First evaluation ≥ 95 %, later ones < 90 %, and the totals of one run."""
    first = next((i for i, e in enumerate(evals) if e["success_rate"] >= SUCCESS), None)
    summary: dict[str, Any] = {
        "reached": first is not None,
        "steps_to_95": None,
        "wall_to_95_s": None,
        "later_evals": 0,
        "later_below_90": 0,
        "final_success": evals[-1]["success_rate"] if evals else None,
        "total_steps": evals[-1]["env_steps"] if evals else 0,
        "total_train_wall_s": evals[-1]["train_wall_s"] if evals else 0.0,
        "eval_wall_s": float(sum(e["eval_wall_s"] for e in evals)),
    }
    if first is not None:
        later = evals[first + 1 :]
        summary.update(
            steps_to_95=evals[first]["env_steps"],
            wall_to_95_s=evals[first]["train_wall_s"],
            later_evals=len(later),
            later_below_90=sum(e["success_rate"] < DIP for e in later),
        )
    return summary


def median_or_none(values: Sequence[float | None]) -> float | None:
    """Median, a None (never reached) counting as +inf; None if the median is not finite."""
    if not values:
        return None
    m = statistics.median(math.inf if v is None else float(v) for v in values)
    return m if math.isfinite(m) else None


def aggregate(runs: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Medians over the seeds of one (env, library)."""
    sums = [r["summary"] for r in runs]
    return {
        "seeds": [r["seed"] for r in runs],
        "reached": sum(s["reached"] for s in sums),
        "steps_to_95": median_or_none([s["steps_to_95"] for s in sums]),
        "wall_to_95_s": median_or_none([s["wall_to_95_s"] for s in sums]),
        "later_below_90": statistics.median(s["later_below_90"] for s in sums),
        "later_evals": statistics.median(s["later_evals"] for s in sums),
        "final_success": statistics.median(s["final_success"] or 0.0 for s in sums),
        "total_train_wall_s": statistics.median(s["total_train_wall_s"] for s in sums),
    }


def ratios(per_lib: dict[str, dict[str, Any]], runs: dict[str, list[dict[str, Any]]]) -> dict:
    """dtail wall / imitation wall to 95 %: of the medians, and per seed."""
    d, i = per_lib.get("dtail"), per_lib.get("imitation")
    out: dict[str, Any] = {"goal": GOAL_RATIO, "median": None, "met": None, "per_seed": {}}
    if d and i and d["wall_to_95_s"] is not None and i["wall_to_95_s"]:
        out["median"] = d["wall_to_95_s"] / i["wall_to_95_s"]
        out["met"] = out["median"] <= GOAL_RATIO
    by_seed = {lib: {r["seed"]: r["summary"] for r in runs.get(lib, [])} for lib in LIBRARIES}
    for seed, ds in by_seed["dtail"].items():
        im = by_seed["imitation"].get(seed)
        if im and ds["wall_to_95_s"] is not None and im["wall_to_95_s"]:
            out["per_seed"][str(seed)] = ds["wall_to_95_s"] / im["wall_to_95_s"]
    return out


def _fmt(value: float | None, spec: str, unit: str = "") -> str:
    return "never" if value is None else format(value, spec) + unit


def print_table(results: dict[str, Any]) -> None:
    n_seeds = len(results["args"]["seeds"])
    head = "median over seeds" if n_seeds > 1 else "one seed"
    print(f"\nGAIL: dtail vs imitation ({head}; wall = training time, evaluation excluded)")
    print(
        f"{'env':<9} {'library':<10} {'>=95%':>6} {'steps to 95%':>13} {'wall to 95%':>12} "
        f"{'later <90%':>11} {'final':>6} {'train wall':>11}"
    )
    for env, per_env in results["envs"].items():
        for lib, agg in per_env["libraries"].items():
            reached = f"{agg['reached']}/{len(agg['seeds'])}"
            later = f"{agg['later_below_90']:g}/{agg['later_evals']:g}"
            print(
                f"{env:<9} {lib:<10} {reached:>6} {_fmt(agg['steps_to_95'], ',.0f'):>13} "
                f"{_fmt(agg['wall_to_95_s'], '.1f', ' s'):>12} {later:>11} "
                f"{agg['final_success']:>6.2f} {agg['total_train_wall_s']:>9.1f} s"
            )
        r = per_env["ratio"]
        if r["median"] is not None:
            verdict = "met" if r["met"] else "not met"
            print(
                f"{env:<9} ratio dtail/imitation wall to 95%: {r['median']:.2f} "
                f"(goal <= {GOAL_RATIO}: {verdict})"
            )
        elif len(per_env["libraries"]) == 2:
            print(f"{env:<9} ratio dtail/imitation wall to 95%: n/a (a side never reached 95%)")


# -------------------------------------------------------------------------------------- main


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        description=(__doc__ or "").splitlines()[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument(
        "--envs", nargs="+", default=list(DEFAULT_MAX_STEPS), choices=list(DEFAULT_MAX_STEPS)
    )
    parser.add_argument("--seeds", nargs="+", type=int, default=[0])
    parser.add_argument(
        "--max-steps",
        type=int,
        default=None,
        help="env steps per run (rounded up to a multiple of 8192); default: 400000 "
        "pendulum, 200000 cartpole",
    )
    parser.add_argument(
        "--stop-after-first",
        action="store_true",
        help="stop a run at its first evaluation with >= 95%% success",
    )
    parser.add_argument("--only", choices=("dtail", "imitation", "both"), default="both")
    parser.add_argument("--n-demos", type=int, default=20)
    parser.add_argument(
        "--demo-seed",
        type=int,
        default=0,
        help="seed of the PPO expert (demos collected from 10000 + this)",
    )
    parser.add_argument("--cache", type=Path, default=Path("runs/cache/bench"))
    parser.add_argument("--imitation-python", type=Path, default=DEFAULT_IMITATION_PYTHON)
    parser.add_argument(
        "--dtail-config",
        type=json.loads,
        default=None,
        help="JSON object passed as GAIL(config=...)",
    )
    parser.add_argument("--torch-threads", type=int, default=1)
    parser.add_argument("--out", type=Path, required=True, help="JSON file of the results")
    return parser.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    args = parse_args(argv)
    libraries = LIBRARIES if args.only == "both" else (args.only,)
    if "dtail" in libraries:
        check_dtail_gail()
    if "imitation" in libraries and not args.imitation_python.exists():
        raise SystemExit(
            f"no imitation venv python at {args.imitation_python}; create it with\n  "
            f"{VENV_COMMAND}\nor pass --imitation-python"
        )
    results: dict[str, Any] = {
        "benchmark": "gail_vs_imitation",
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "command": [sys.executable, *sys.argv],
        "args": {k: str(v) if isinstance(v, Path) else v for k, v in vars(args).items()},
        "protocol": {
            "eval_every": EVAL_EVERY,
            "eval_episodes": EVAL_EPISODES,
            "eval_seeds": "1_000_000 + i",
            "success": SUCCESS,
            "dip": DIP,
            "goal_ratio": GOAL_RATIO,
        },
        "machine": {
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "loadavg_start": list(os.getloadavg()),
        },
        "envs": {},
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    workdir = Path(tempfile.mkdtemp(prefix="gail_vs_imitation-"))

    def write() -> None:
        tmp = args.out.with_name(args.out.name + ".tmp")
        tmp.write_text(json.dumps(results, indent=1))
        tmp.replace(args.out)

    for env in args.envs:
        requested = args.max_steps or DEFAULT_MAX_STEPS[env]
        max_steps = math.ceil(requested / EVAL_EVERY) * EVAL_EVERY
        demos, arrays, demo_info = get_demos(env, args.n_demos, args.demo_seed, args.cache)
        runs: dict[str, list[dict[str, Any]]] = {lib: [] for lib in libraries}
        per_env: dict[str, Any] = {
            "max_steps": max_steps,
            "demos": demo_info,
            "runs": runs,
            "libraries": {},
        }
        results["envs"][env] = per_env
        for seed in args.seeds:
            for lib in libraries:
                if lib == "dtail":
                    result = run_dtail(
                        env,
                        demos,
                        seed,
                        max_steps,
                        config=args.dtail_config,
                        stop_after_first=args.stop_after_first,
                        torch_threads=args.torch_threads,
                    )
                else:
                    result = run_imitation(
                        args.imitation_python,
                        env,
                        arrays,
                        seed,
                        max_steps,
                        stop_after_first=args.stop_after_first,
                        torch_threads=args.torch_threads,
                        workdir=workdir,
                    )
                result["summary"] = summarize(result["evals"])
                result["loadavg_after"] = list(os.getloadavg())
                runs[lib].append(result)
                s = result["summary"]
                log(
                    f"[{lib} {env} seed {seed}] first >= 95%: "
                    f"{_fmt(s['steps_to_95'], ',.0f', ' steps')}, "
                    f"{_fmt(s['wall_to_95_s'], '.1f', ' s')};"
                    f" later < 90%: {s['later_below_90']}/{s['later_evals']}; "
                    f"load {os.getloadavg()[0]:.2f}"
                )
                per_env["libraries"] = {lib: aggregate(r) for lib, r in runs.items() if r}
                per_env["ratio"] = ratios(per_env["libraries"], runs)
                write()
    results["machine"]["loadavg_end"] = list(os.getloadavg())
    write()
    print_table(results)
    print(f"\nresults: {args.out}")
    return results


if __name__ == "__main__":
    main()
