# Session 5: the shipped model (ct_cpu_v4_student, 55 min on the 25-point grid) fine-tuned for
# 45 more minutes on the 4x finer grid: a two-stage grid curriculum, as iCT refines its grid
# during training. Compare with ct_cpu_v4_student_long (the same 100+ minutes, 25 points only).
base: ct_cpu_v5_fine4.yaml
name: ct_cpu_v5_fine4_warm
train:
  init_from: runs/ct_cpu_v4_student
  warmup_steps: 0  # the weights are trained already; lr is constant after warm-up anyway
  max_minutes: 45
