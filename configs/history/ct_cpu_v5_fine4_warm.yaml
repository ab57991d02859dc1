# v5: the model then shipped (ct_cpu_v4_student, 55 min on the 25-point grid) fine-tuned for
# 45 more minutes on a 4x finer consistency grid (97 points; the sampler's 25 are every 4th):
# a two-stage grid curriculum, as iCT refines its grid during training. Compare with
# ct_cpu_v4_student_long (the same start, 55 more minutes on the 25 points only).
# Hypothesis: the coarse grid pulls few-step samples towards the posterior mean, and a wave's
# random phase averages away (the samples hold the hands up without swinging).
# Stopped after 1,900 steps (16 minutes) to free the core for ct_cpu_v5_gi; not
# benchmarked. At that point 8 seeds of "a person waves both hands" (NFE 2, omega 4) gave latents
# with std 0.108 against the shipped model's 0.090: a little more variety, no swinging waves.
base: ct_cpu_v4_student.yaml
name: ct_cpu_v5_fine4_warm
train:
  grid_refine: 4
  init_from: runs/ct_cpu_v4_student
  warmup_steps: 0  # the weights are trained already; lr is constant after warm-up anyway
  max_minutes: 45
