#!/usr/bin/env bash
# Session 36: seed 2's 3M run when seed 0's or seed 1's ends, the screens when both have.
cd /work/run36
d=runs/s36
until [ -f $d/fresh3m-ret1_s0/out.json ] || [ -f $d/fresh3m-ret1_s1/out.json ]; do sleep 20; done
(PYTHONPATH=/work/run36 /work/main/.venv/bin/python runs/s36/fresh.py runs/s34/bcinit-dapg1-ret1_s2/checkpoints/source.pt \
  fresh3m-ret1_s2 2 3000000 3000000 adapt_fresh_head=true adapt_log_std_init=-1.0 adapt_trpo_bc_weight=0.0 \
  trpo_retention_weight=1.0 eval_every=50 > /work/s36_s2.out 2>&1 &)
until [ -f $d/fresh3m-ret1_s0/out.json ] && [ -f $d/fresh3m-ret1_s1/out.json ]; do sleep 20; done
bash runs/s36/screens.sh > /work/s36_screens.out 2>&1
