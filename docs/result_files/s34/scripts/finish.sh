#!/usr/bin/env bash
# copy the three runs' result files and print their rows and curves
cd /work/main
for s in 0 1 2; do
  d=docs/result_files/s34/ch5_bcinit_ret1_s$s; mkdir -p $d
  cp runs/s34/bcinit-dapg1-ret1_s$s/result.json $d/ 2>/dev/null
done
.venv/bin/python runs/s34/res.py "runs/s34/bcinit-dapg1-ret1_s*"
.venv/bin/python - <<'PY'
import json, glob, statistics as st
rows = []
for f in sorted(glob.glob("runs/s34/bcinit-dapg1-ret1_s*/result.json")):
    m = list(json.load(open(f))["metrics"]["methods"].values())[0]
    rows.append((100 * m["source_before"]["success_rate"], 100 * m["target_after"]["success_rate"], 100 * m["source_after"]["success_rate"], m["deterioration_pp"]))
for i, name in enumerate(("door before", "hammer", "door after", "deterioration")):
    v = [r[i] for r in rows]
    print(name, v, round(st.mean(v), 1), "±", round(st.stdev(v), 1) if len(v) > 1 else "")
PY
for s in 0 1 2; do .venv/bin/python -m dtail.eval.scalars --bin 200000 runs/s34/bcinit-dapg1-ret1_s$s/tensorboard/adapt eval/door/success eval/hammer/success adapt/hammer/trpo/retention_kl; done
