"""Every table of chapters 3–5 in one command: one multirun of every table experiment ×
seeds, then one report.

::

    python -m dtail.experiments.reproduce [--seeds 0,1,2] [--out runs/tables]
        [--launcher joblib_local|ray|basic] [--jobs 2] [--adroit]
        [--update-docs docs/results.md] [--dry-run] [HYDRA_OVERRIDE ...]

It runs ``dtail -m experiment=<TABLE_EXPERIMENTS> seed=<seeds> hydra.sweep.dir=<out>``
(every experiment with its shipped methods and budgets, which are the ones the tables of
docs/results.md were measured with), then ``python -m dtail.eval.aggregate <out>``, which
writes ``<out>/report.md`` (every per-method metric, Tables 3.3, 4.3 and 5.3–5.6) and
``<out>/report.json``, and with ``--update-docs`` rewrites the generated tables block of a
page. Run it again with the same arguments after an interruption: each job resumes from the
stages its run folder holds (``<out>/<job number>``, numbered in the sweep's fixed order).
``--adroit`` adds the Door → Hammer experiments, which need their demonstrations
(docs/experts.md). Extra overrides reach every job (``++key=value`` for a key that only some
experiments have).
"""

from __future__ import annotations

import argparse
import shlex
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

__all__ = ["ADROIT_EXPERIMENTS", "TABLE_EXPERIMENTS", "commands", "main"]

#: Table → the experiment configs whose runs fill it (its columns), in column order.
TABLE_EXPERIMENTS: dict[str, tuple[str, ...]] = {
    "3.3": ("dail_pendulum_acrobot", "dail_pendulum_cartpole", "dail_acrobot_cartpole"),
    "4.3": ("tail_pendulum_cartpole", "tail_windowopen_windowclose"),
    "5.3-5.6": ("dtail_pendulum_cartpole", "dtail_windowopen_windowclose"),
}
#: The Door → Hammer columns (``--adroit``): they need Door / Hammer demonstrations.
ADROIT_EXPERIMENTS: dict[str, tuple[str, ...]] = {
    "3.4": ("dail_door_friction4", "dail_hammer_mass1"),
    "4.3": ("tail_door_hammer",),
    "5.3-5.6": ("dtail_door_hammer",),
}
_LAUNCHERS = ("joblib_local", "ray", "basic")


def _seeds(text: str) -> list[int]:
    try:
        seeds = [int(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"seeds must be integers like 0,1,2, got {text!r}"
        ) from None
    if not seeds or len(set(seeds)) != len(seeds) or min(seeds) < 0:
        raise argparse.ArgumentTypeError(f"seeds must be distinct integers >= 0, got {text!r}")
    return seeds


def experiments(*, adroit: bool = False) -> list[str]:
    """The experiment configs of the tables, in table order."""
    out = [e for names in TABLE_EXPERIMENTS.values() for e in names]
    if adroit:
        out += [e for names in ADROIT_EXPERIMENTS.values() for e in names]
    return out


def commands(
    *,
    seeds: Sequence[int],
    out: str | Path,
    launcher: str = "joblib_local",
    jobs: int = 2,
    adroit: bool = False,
    update_docs: str | Path | None = None,
    overrides: Sequence[str] = (),
) -> list[list[str]]:
    """The two commands (the multirun, then the aggregate) as argument lists.

    Raises:
        ValueError: an unknown launcher, jobs < 1, no seeds.
    """
    if launcher not in _LAUNCHERS:
        raise ValueError(f"launcher must be one of {_LAUNCHERS}, got {launcher!r}")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be an integer >= 1, got {jobs!r}")
    if not seeds:
        raise ValueError("seeds must not be empty")
    folder = Path(out)
    script = Path(sys.executable).with_name("dtail")  # the console script of this install
    dtail = [str(script)] if script.is_file() else [sys.executable, "-m", "dtail.cli"]
    sweep = [
        *dtail,
        "-m",
        "experiment=" + ",".join(experiments(adroit=adroit)),
        "seed=" + ",".join(str(s) for s in seeds),
        f"hydra.sweep.dir={folder}",
    ]
    if launcher != "basic":
        sweep.append(f"hydra/launcher={launcher}")
    if launcher == "joblib_local":
        sweep.append(f"hydra.launcher.n_jobs={jobs}")
    sweep += list(overrides)
    report = [
        sys.executable,
        "-m",
        "dtail.eval.aggregate",
        str(folder),
        "--out",
        str(folder / "report.md"),
        "--json",
        str(folder / "report.json"),
    ]
    if update_docs is not None:
        report += ["--update-docs", str(update_docs)]
    return [sweep, report]


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m dtail.experiments.reproduce`` (module docstring)."""
    parser = argparse.ArgumentParser(
        prog="python -m dtail.experiments.reproduce",
        description="Run every experiment of Tables 3.3, 4.3 and 5.3-5.6 over the seeds as "
        "one Hydra multirun, then write one report of all of them.",
    )
    parser.add_argument("--seeds", type=_seeds, default=[0, 1, 2], help="default 0,1,2")
    parser.add_argument("--out", type=Path, default=Path("runs/tables"), help="sweep folder")
    parser.add_argument("--launcher", choices=_LAUNCHERS, default="joblib_local")
    parser.add_argument("--jobs", type=int, default=2, help="parallel jobs (joblib_local)")
    parser.add_argument("--adroit", action="store_true", help="add the Door → Hammer columns")
    parser.add_argument("--update-docs", type=Path, metavar="PAGE", help="e.g. docs/results.md")
    parser.add_argument("--dry-run", action="store_true", help="print the commands only")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides for every job")
    args = parser.parse_args(argv)
    try:
        steps = commands(
            seeds=args.seeds,
            out=args.out,
            launcher=args.launcher,
            jobs=args.jobs,
            adroit=args.adroit,
            update_docs=args.update_docs,
            overrides=args.overrides,
        )
    except ValueError as err:
        parser.error(str(err))
    for step in steps:
        print("$ " + shlex.join(step), flush=True)
        if args.dry_run:
            continue
        done = subprocess.run(step, check=False)
        if done.returncode != 0:
            print(
                f"error: {shlex.join(step[:5])} ... exited with {done.returncode}", file=sys.stderr
            )
            return done.returncode
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
