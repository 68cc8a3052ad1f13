# Which run folder gives which rows of the generated tables block of docs/results.md.
# Regenerate that block (on the machine that holds runs/):
#   python -m dtail.eval.aggregate.pool docs/results_sources.yaml runs/tables_pooled
#   python -m dtail.eval.aggregate runs/tables_pooled --update-docs docs/results.md
# A fresh reproduction has every row in one folder and needs no manifest (docs/experiments.md,
# "Every table in one command"). Folders are relative to this file; the commands that made
# each one are in docs/results.md.
# The ../runs/ folders below were lost with session 8's machine: until they are rerun, only
# the entries under docs/result_files (result files kept in the repository) can be pooled.
# Table 3.3: session 6 (absorbing states) and session 5 (thesis preset, TRPO)
- folder: ../runs/ch3b
  methods: [DAIL-GAN, "DAIL-GAN (untrained D)", "DAIL-GAN (ending only)"]
- folder: ../runs/ch3
  methods: ["DAIL-GAN (thesis)", TRPO]
- folder: ../runs/gama_pc
  methods: [GAMA-PA]
- folder: ../runs/gama_pc_s1
  methods: [GAMA-PA]
- folder: ../runs/gama_pc_s2
  methods: [GAMA-PA]
- folder: ../runs/gama_pa2
  methods: [GAMA-PA]
- folder: ../runs/gama_pa_s1
  methods: [GAMA-PA]
- folder: ../runs/gama_pa_s2
  methods: [GAMA-PA]
- folder: ../runs/gama_ac2
  methods: [GAMA-PA]
- folder: ../runs/gama_ac_s1
  methods: [GAMA-PA]
- folder: ../runs/gama_ac_s2
  methods: [GAMA-PA]
# Table 3.3 (session 10): Pendulum → Acrobot with ours holding its endings, every row, 3 seeds;
# Pendulum → CartPole seed 0, every row (the same code; runs/t33, made at 457f5d5)
- folder: result_files/ch3pa_s10
  methods: [DAIL-GAN, "DAIL-GAN (thesis)", "DAIL-GAN (untrained D)", "DAIL-GAN (ending only)",
            GAMA-PA, TRPO]
# Table 3.4 (session 7): Door → Door (friction 4), every row
- folder: ../runs/ch3door
  methods: [DAIL-GAN, "DAIL-GAN (thesis)", "DAIL-GAN (untrained D)", "DAIL-GAN (ending only)",
            GAIL, TRPO]
# Table 3.4 (session 9): Hammer → Hammer (mass 1), seed 0, every row
- folder: result_files/ch3hammer_s0
  methods: [DAIL-GAN, "DAIL-GAN (thesis)", "DAIL-GAN (untrained D)", "DAIL-GAN (ending only)",
            GAIL, TRPO]
# Table 3.4 (session 11): GAMA-PA on both Adroit shifts, 3 seeds (its Adroit alignment tasks)
- folder: result_files/ch3gama34
  methods: [GAMA-PA]
# Table 4.3: session 6 (absorbing states, NFQI + TA-TL) and session 5 (literal preset, BC)
- folder: ../runs/ch4b
  methods: [TAIL-GAN, "TAIL-GAN (untrained D)", "TAIL-GAN (ending only)"]
- folder: ../runs/ch4
  methods: ["TAIL-GAN (literal)", BC]
- folder: ../runs/ch4wb
  methods: [TAIL-GAN, "TAIL-GAN (untrained D)"]
- folder: ../runs/ch4w
  methods: ["TAIL-GAN (literal)", BC]
- folder: ../runs/ch4bc
  methods: ["TAIL-GAN [bc20]", "TAIL-GAN (untrained D) [bc20]"]
- folder: ../runs/nfqi_agg
  methods: ["NFQI + TA-TL"]
- folder: ../runs/nfqi_ww_agg
  methods: ["NFQI + TA-TL"]
# Table 4.3 (session 10): Door → Hammer, TAIL-GAN and BC, seed 0
- folder: result_files/ch4dh_s0
  methods: [TAIL-GAN]
# Table 4.3 (session 11): Door → Hammer, NFQI + TA-TL, seed 0
- folder: result_files/ch4dh_nfqi_s0
  methods: ["NFQI + TA-TL"]
- folder: result_files/ch4dh_more_s0
  methods: ["TAIL-GAN (literal)", "TAIL-GAN (untrained D)"]
# Tables 5.3-5.6: sessions 4-6
- folder: ../runs/pc_final
  methods: [PPO, DTAIL-GAN, "DTAIL-GAN (thesis)", "DTAIL-GAN + fine-tuning", "GAIL + fine-tuning",
            BC, "BC + fine-tuning", "BC (joint)", "PPO + fine-tuning"]
- folder: ../runs/wo_dtail
  methods: [DTAIL-GAN, "DTAIL-GAN (thesis)", "DTAIL-GAN + fine-tuning", "GAIL + fine-tuning",
            "PPO + fine-tuning"]
- folder: ../runs/wo_bc
  methods: [BC, "BC + fine-tuning", "BC (joint)"]
# Tables 5.3–5.6 (session 9): Door → Hammer, seed 0, every row but PPO (scripted experts)
- folder: result_files/ch5dh_s0
  methods: [DTAIL-GAN, "DTAIL-GAN (thesis)", "DTAIL-GAN + fine-tuning", "GAIL + fine-tuning",
            "PPO + fine-tuning"]
# Session 12: Table 3.3's CartPole columns with today's code, every row (with ch3pa_s10's
# Pendulum → CartPole seed 0, these replace the lost ../runs folders' CartPole cells), and
# every Adroit BC cell with the Adroit BC settings, 3 seeds (replacing the session 7-10 BC
# cells above)
- folder: result_files/ch3pc_s12
  methods: [DAIL-GAN, "DAIL-GAN (thesis)", "DAIL-GAN (untrained D)", "DAIL-GAN (ending only)",
            GAMA-PA, TRPO]
- folder: result_files/ch3ac_s12
  methods: [DAIL-GAN, "DAIL-GAN (thesis)", "DAIL-GAN (untrained D)", "DAIL-GAN (ending only)",
            GAMA-PA, TRPO]
- folder: result_files/adroit_bc_s12
  methods: [BC, "BC + fine-tuning", "BC (joint)"]
# Session 13: Table 4.3 Door → Hammer, 3 seeds at 300k steps (TAIL-GAN seed 0: ch4dh_s0 above),
# (TAIL-GAN with the experiment's 1M steps, result_files/ch4dh_1m_s13, is the generated
# block's "[1M]" row, added by hand: pooled with these it would mix the two budgets);
# Tables 5.3–5.5 Door → Hammer: DTAIL-GAN from a BC fit (variants, seed 0)
- folder: result_files/ch4dh_s13
  methods: [TAIL-GAN, "TAIL-GAN (ending only)", "PPO + fine-tuning"]
- folder: result_files/ch5dh_bcinit_s13
  methods: ["DTAIL-GAN [bcinit]", "DTAIL-GAN [bcinit-lr]", "DTAIL-GAN [bcinit-nc]"]
# Session 14 (added to the generated block by hand, marked "(s14)"; variants at 1M steps):
# result_files/ch3hammer_1m_s14 (Table 3.4 Hammer → Hammer (mass 1): DAIL-GAN [1M],
# [1M-expertnorm], GAIL [1M], [1M-state], [bcinit-state*]), result_files/ch4dh_demoloss_s14
# (Table 4.3 TAIL-GAN [demo_loss]) and result_files/ch4dh_1m_s13/tdh1m_ending_s2.
# Session 15: seeds 1 and 2 of Table 3.4 Hammer → Hammer (mass 1) at 200k (every row that
# had seed 0 only) and of Table 4.3 Door → Hammer's literal, untrained-D (300k) and NFQI + TA-TL
# rows; added to the generated block by hand, marked "(s15)"
- folder: result_files/ch3hammer_s15
  methods: [DAIL-GAN, "DAIL-GAN (thesis)", "DAIL-GAN (untrained D)", "DAIL-GAN (ending only)",
            GAIL, TRPO]
- folder: result_files/ch4dh_more_s15
  methods: ["TAIL-GAN (literal)", "TAIL-GAN (untrained D)"]
- folder: result_files/ch4dh_nfqi_s15
  methods: ["NFQI + TA-TL"]
# Session 15, added by hand: result_files/ch3hammer_1m_s15 (DAIL-GAN [1M] seed 2, pooled with
# ch3hammer_1m_s14's seeds 0-1) and result_files/ch4ww_nfqi_s15 (NFQI + TA-TL [levels5], a
# variant reported in docs/baselines.md, not in the tables)
# Session 15, added by hand: result_files/ch4dh_1m_s15 (Table 4.3 Door → Hammer: TAIL-GAN
# (literal) [1M], 3 seeds, and TAIL-GAN [1M] seeds 3-4, pooled with ch4dh_1m_s13's seeds 0-2)
# Session 16, added by hand: result_files/ch4dh_s16 (Table 4.3 Door → Hammer: TAIL-GAN
# [1M-linear], 7 seeds, and TAIL-GAN [1M-demo_states], seeds 3-4) and result_files/ch4ww_nfqi_s16
# (NFQI + TA-TL [rprop], seed 0, a variant reported in docs/baselines.md, not in the tables)
# and result_files/ch5dh_s16 (Tables 5.3-5.6 Door → Hammer, the five preset rows, seeds 1-2,
# pooled with ch5dh_s0's seed 0)
# Session 17, added by hand: result_files/ch4dh_s17 (Table 4.3 Door → Hammer: TAIL-GAN
# [1M-freeze50], seeds 0-1) and result_files/s17_spread (single-seed runs: the variance floor
# feature_spread, and TAIL-GAN with β = 1; docs/results.md "Session 17", not in the tables)
# Session 18, added by hand: result_files/s18_dapg/1M-dapg0.2_s{1,2,3} (Table 4.3 Door →
# Hammer: TAIL-GAN [1M-dapg], seeds 1-3); the folder's other runs are single-seed
# explorations (docs/results.md "Session 18", not in the tables)
# Session 21, added by hand: result_files/ch4ww_nfqi_s15 with result_files/s21/nfqiw5_s{3,4}
# (Table 4.3 WindowOpen → WindowClose NFQI + TA-TL, 17 actions, seeds 0-4, replacing the
# session-6 cell; s21/nfqiw3_s{3,4} are the 9-action side of the check) and
# result_files/s21/door-dapg1-ls2-bal0.75* (Table 3.4 Door → Door (friction 4), DAIL-GAN
# [door-dapg1-ls2-bal0.75] and its untrained-D control, seeds 0-2)
# Session 22, added by hand: result_files/s22/spread10_s{0..6} (Table 4.3 Door → Hammer:
# TAIL-GAN [1M-spread10], F's variance floor μ = 10, seeds 0-6); result_files/s22/beta1_s0
# (its β = 1 control, one seed) and s22/nfqiw5-300_s* (NFQI + TA-TL at 300 + 300 iterations,
# docs/baselines.md) are reported in the text, not in the tables
# Session 23, added by hand: result_files/s23/spread10-2M_s{0..6} (Table 4.3 Door → Hammer:
# TAIL-GAN [2M-spread10], session 22's [1M-spread10] runs continued to 2M by extend=true);
# result_files/s23/lin2M_s{0..6} (TAIL-GAN [2M-spread10-linear], the linear schedule over 2M steps;
# seeds 0, 4, 5 finished in session 24)
# Session 24, added by hand: result_files/s24/lin2M_s{7..10} (the same row, fresh seeds 7-10)
# Session 26, added by hand: result_files/s26/lin_s15 (the same row, seed 15, the entropy
# check's control) and result_files/s25/ent_s1 with s26/ent_s{15..18} (TAIL-GAN
# [2M-spread10-linear-ent0.01], TRPO's entropy bonus 0.01); result_files/s24/lin3M_s{1,7},
# s25/lin3M_s{11,12} and s26/lin3M_s{13,14} (TAIL-GAN [3M-spread10-linear])
# Session 27, added by hand: result_files/s27/dtonly_s{1,9,10} (TAIL-GAN
# [2M-spread10-linear-DTonly]: that setting with target_weight 1, the target discriminator alone);
# result_files/s27/ch5dh2M_s{0,1} (stage records only: DTAIL-GAN at 2M + 2M, stopped) and
# s27/ch5dh_trpo_s* (DTAIL-GAN [1M-trpo]) are reported in the text, not in the tables
