#!/usr/bin/env bash
# Session 35: NFQI + TA-TL on WindowOpen -> WindowClose, the target's best_window selection (seeds 0-4)
# and the best_return control on seed 3, one at a time.
cd /work/main
run() { DTAIL_CACHE=runs/cache .venv/bin/dtail experiment=tail_windowopen_windowclose "methods=['NFQI + TA-TL']" seed=$1 "${@:3}" variant=$2 hydra.run.dir=runs/s35/nfqiw-$2_s$1; }
run 3 br
for s in 3 0 1 2 4; do run $s bw ++nfqi_tatl.target.selection=best_window; done
