#!/usr/bin/env bash
# Session 36 (amended 16:10): after the warm-up screen, λ 0.3 and the reviews with DAPG weight 10,
# one at a time, from the worktree at 8ffe2d4.
cd /work/run36b
src=runs/s34/screen-dapg1-ls2_s50/checkpoints/source.pt
common="adapt_fresh_head=true adapt_log_std_init=-1.0 adapt_trpo_bc_weight=0.0 trpo_retention_weight=1.0 eval_every=50"
py() { PYTHONPATH=/work/run36b /work/main/.venv/bin/python runs/s36/fresh.py "$@"; }
until [ -f runs/s36/warm200k-w1_s50/out.json ]; do sleep 10; done
py $src lam0.3-w1_s50 50 2000000 800000 $common lam=0.3
py $src bc10-w1_s50 50 2000000 800000 $common trpo_bc_weight=10.0
