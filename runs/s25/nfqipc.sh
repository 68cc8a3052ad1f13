#!/bin/bash
# NFQI + TA-TL on Pendulum -> CartPole with q_init fresh and 3000 steps per fit, seeds $@ in turn
cd /work/main
export DTAIL_CACHE=/work/main/runs/cache
for s in "$@"; do
  d=runs/s25/nfqipc_fresh_s$s
  start=$(date +%s)
  .venv/bin/dtail experiment=tail_pendulum_cartpole "methods=['NFQI + TA-TL']" seed=$s \
    ++nfqi_tatl.source.q_init=fresh ++nfqi_tatl.target.q_init=fresh \
    ++nfqi_tatl.source.max_updates=3000 ++nfqi_tatl.source.epochs=1000 \
    ++nfqi_tatl.target.max_updates=3000 ++nfqi_tatl.target.epochs=1000 \
    variant=fresh3000 hydra.run.dir=$d > $d.log 2>&1
  echo "nfqipc_fresh seed $s rc=$? wall=$(( $(date +%s)-start ))s $(date)" >> runs/s25/streams.log
done
