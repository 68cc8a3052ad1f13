#!/usr/bin/env bash
# $1 seed, $2 variant name, $3 override
cd /work/main
s=$1
DTAIL_CACHE=runs/cache .venv/bin/dtail experiment=dtail_door_hammer seed=$s "methods=['DTAIL-GAN']" \
    ++agent.learner=trpo ++agent.ppo_bc_weight=0.0 ++agent.distill_weight=0.0 \
    ++agent.normalize_reward=true ++agent.log_std_init=-1.0 ++agent.lr=0.0003 \
    ++agent.disc_lr=0.0003 ++agent.batch_size=256 ++agent.target_kl=0.02 \
    budget.adapt_timesteps=2000000 task_settings.eval_every=25 $3 variant=$2 \
    hydra.run.dir=runs/s33/$2_s$s
