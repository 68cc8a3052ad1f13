"""Runs every benchmark side by side and prints the ratios against their targets.

    python benchmarks/run_all.py [--repeats 5] [--json results.json]

Each ratio is other / dtail of median per-call times measured interleaved in this run.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_buffer
import bench_gae
import bench_losses
import bench_mlp


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--json", type=Path, default=None, help="write the rows as JSON here")
    args = parser.parse_args()
    import torch

    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"torch {torch.__version__} ({torch.get_num_threads()} threads)"
    )
    rows = []
    for mod in (bench_buffer, bench_gae, bench_mlp, bench_losses):
        rows += mod.run(repeats=args.repeats)
    missed = [r for r in rows if r["target"] is not None and r["ratio"] < r["target"]]
    print(f"\n{len(rows) - len(missed)} of {len(rows)} targets met")
    for r in missed:
        print(f"  missed: {r['benchmark']} vs {r['vs']}: {r['ratio']:.2f}× < {r['target']}×")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
