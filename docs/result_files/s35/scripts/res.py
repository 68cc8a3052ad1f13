"""Session 35: the [bcinit-dapg1-ret1-fresh] rows: door before from session 34's result.json
(the same source checkpoints), hammer and door after from this session's out.json.
python res.py [runs folder pattern, default runs/s35/fresh-ret1_s{s}]"""
import json
import sys
import numpy as np
pattern = sys.argv[1] if len(sys.argv) > 1 else "runs/s35/fresh-ret1_s{s}"
rows = []
for s in (0, 1, 2):
    r = json.load(open(f"runs/s34/bcinit-dapg1-ret1_s{s}/result.json"))
    m = next(iter(r["metrics"]["methods"].values()))
    o = json.load(open(pattern.format(s=s) + "/out.json"))
    b = m["source_before"]["success_rate"]
    rows.append((s, b, o["hammer"], o["door"], round(100 * (b - o["door"])), o["wall_s"]))
    print(f"| {s} | {100*b:.0f} % | {100*o['hammer']:.0f} % | {100*o['door']:.0f} % | {rows[-1][4]} pp | {o['wall_s']} s |")
a = np.array([[100 * b, 100 * h, 100 * d, det] for _, b, h, d, det, _ in rows])
mu, sd = a.mean(0), a.std(0, ddof=1)
print("| mean | " + " | ".join(f"{x:.1f} ± {y:.1f}" for x, y in zip(mu, sd)) + " |")
