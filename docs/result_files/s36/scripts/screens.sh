#!/usr/bin/env bash
# Session 36: the second core's screens, one at a time (tuning seed 50), from the worktree at 8ffe2d4.
# Only its first run (warm200k) ran: the script was stopped at 16:10 while that run went on,
# and screens2.sh ran the rest (the amendment in docs/results.md, "Session 36"); lam0.5 never ran.
cd /work/run36b
src=runs/s34/screen-dapg1-ls2_s50/checkpoints/source.pt
common="adapt_fresh_head=true adapt_log_std_init=-1.0 adapt_trpo_bc_weight=0.0 trpo_retention_weight=1.0 eval_every=50"
py() { PYTHONPATH=/work/run36b /work/main/.venv/bin/python runs/s36/fresh.py "$@"; }
py $src warm200k-w1_s50 50 2000000 800000 $common adapt_embedding_warmup=200000
py $src lam0.3-w1_s50 50 2000000 800000 $common lam=0.3
py $src lam0.5-w1_s50 50 2000000 800000 $common lam=0.5
