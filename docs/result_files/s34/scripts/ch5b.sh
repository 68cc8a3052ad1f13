#!/usr/bin/env bash
# Chapter 5 Door -> Hammer, DTAIL-GAN under TRPO from a BC fit (session 34).
# $1 seed, $2 variant name, $3 adaptation steps, then any further overrides.
cd /work/main
s=$1; v=$2; adapt=$3; shift 3
DTAIL_CACHE=runs/cache .venv/bin/dtail experiment=dtail_door_hammer seed=$s "methods=['DTAIL-GAN']" \
    ++agent.learner=trpo ++agent.ppo_bc_weight=0.0 ++agent.distill_weight=0.0 \
    ++agent.normalize_reward=true ++agent.log_std_init=-1.0 ++agent.lr=0.0003 \
    ++agent.disc_lr=0.0003 ++agent.batch_size=256 ++agent.target_kl=0.02 \
    ++agent.contrastive_weight=0.0 \
    ++agent.anchor_pretrain_epochs=1000 ++agent.anchor_pretrain_lr_schedule=linear \
    '++agent.embedding_hidden=[256,256]' '++agent.generator_hidden=[256]' ++agent.activation=relu \
    ++agent.trpo_bc_weight=1.0 \
    budget.adapt_timesteps=$adapt task_settings.eval_every=25 "$@" variant=$v \
    hydra.run.dir=runs/s34/${v}_s$s
