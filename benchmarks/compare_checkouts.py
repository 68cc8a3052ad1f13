"""DTAIL-GAN's env steps per second in two checkouts of dtail, side by side, against SB3 PPO:
did a change make training faster? (docs/benchmarks.md)

    git worktree add /tmp/before <commit>      # and build or copy dtail/_rust.abi3.so into it
    python benchmarks/compare_checkouts.py /tmp/before . [--task window-open]
        [--env-workers 1] [--steps 10000] [--repeats 6]

Each measurement is `benchmarks/profile_dtail.py`'s, run by that checkout's own copy of the
script in a fresh Python process with the checkout first on `PYTHONPATH` (so each side
imports its own `dtail`, whose Rust extension must be built in place), in the order
before, after, SB3 PPO (`DummyVecEnv`, measured with the second checkout), reversed every
other repeat. Printed: every rate, the medians, the ratio after / before (of the medians,
and per repeat) and each side against SB3.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

_MEASURE = """
import json, sys, torch
sys.path.insert(0, {bench!r})
torch.set_num_threads(1)
import profile_dtail as p
if {kind!r} == "sb3":
    rate = p.sb3_ppo({task!r}, {steps})
else:
    rate = p.profile_dtail({task!r}, p._demos({task!r}), {steps}, {workers})[1]
print(json.dumps(rate))
"""


def measure(root: Path, kind: str, task: str, steps: int, workers: int) -> float:
    """Env steps / s of one measurement ("dtail" or "sb3") with the checkout at `root`."""
    code = _MEASURE.format(
        bench=str(root / "benchmarks"), kind=kind, task=task, steps=steps, workers=workers
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=root,
        env={"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"},
        capture_output=True,
        text=True,
    )
    if out.returncode != 0:
        raise RuntimeError(f"the measurement in {root} failed:\n{out.stderr[-2000:]}")
    return float(json.loads(out.stdout.strip().splitlines()[-1]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before", type=Path, help="the checkout before the change")
    parser.add_argument("after", type=Path, help="the checkout with the change")
    parser.add_argument("--task", default="window-open", choices=["pendulum", "window-open"])
    parser.add_argument("--env-workers", type=int, default=1)
    parser.add_argument("--steps", type=int, default=10_000)
    parser.add_argument("--repeats", type=int, default=6)
    args = parser.parse_args()
    sides = {
        "before": (args.before.resolve(), "dtail"),
        "after": (args.after.resolve(), "dtail"),
        "SB3 PPO": (args.after.resolve(), "sb3"),
    }
    for root, _ in sides.values():
        if not (root / "benchmarks" / "profile_dtail.py").is_file():
            raise SystemExit(f"{root} is not a dtail checkout (no benchmarks/profile_dtail.py)")
        if not any((root / "dtail").glob("_rust*")):
            raise SystemExit(
                f"{root}/dtail has no built Rust extension: build it there (`maturin develop`) "
                "or copy dtail/_rust.abi3.so from a build of the same Rust code"
            )
    rates: dict[str, list[float]] = {k: [] for k in sides}
    order = list(sides)
    for r in range(args.repeats):
        for name in order if r % 2 == 0 else order[::-1]:
            root, kind = sides[name]
            rates[name].append(measure(root, kind, args.task, args.steps, args.env_workers))
            print(f"repeat {r + 1}: {name:<8} {rates[name][-1]:7,.0f} env steps / s", flush=True)
    med = {k: statistics.median(v) for k, v in rates.items()}
    print(f"\n{args.task}, env_workers {args.env_workers}: env steps / s (median; runs)")
    for name, runs in rates.items():
        print(f"  {name:<8} {med[name]:7,.0f}  {[round(x) for x in runs]}")
    paired = [a / b for a, b in zip(rates["after"], rates["before"], strict=True)]
    print(
        f"  after / before: {med['after'] / med['before']:.2f}x "
        f"(per repeat {', '.join(f'{x:.2f}' for x in paired)})"
    )
    print(
        f"  against SB3 PPO: before {med['before'] / med['SB3 PPO']:.2f}x, "
        f"after {med['after'] / med['SB3 PPO']:.2f}x"
    )
    print(f"load average: {Path('/proc/loadavg').read_text().split()[:3]}")


if __name__ == "__main__":
    main()
