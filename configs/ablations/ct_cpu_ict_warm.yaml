# ct_cpu_ict_warm: the improved consistency-training recipe (configs/ct_cpu_ict.yaml) started from
# the shipped denoiser instead of from scratch, read back from public/models by
# `mlct runs-from-models --out runs/v7_from_models`. The shipped model was trained on a fixed
# 25-point grid, so the curriculum starts finer (40 intervals) and doubles to 1,280 over 60,000
# steps (6 stages of 10,000) at half the learning rate. Compared with ct_cpu_ict at equal CPU hours
# on `mlct bench pairs` (docs/RESULTS.md).
base: ct_cpu_ict.yaml
name: ct_cpu_ict_warm
train:
  init_from: runs/v7_from_models/ct
  lr: 0.0001
  n_start: 40
  curriculum_steps: 60000
  max_steps: 60000
