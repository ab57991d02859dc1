# Session 5: the shipped recipe (ct_cpu_v4_student) trained on a 4x finer consistency grid
# (97 points; the sampler keeps the 25-point grid, which is every 4th training point).
# Hypothesis: the coarse grid pulls few-step samples towards the posterior mean, and the waves'
# random phase averages away (the samples keep ~60% of the real wrist oscillation).
base: ct_cpu_v4_student.yaml
name: ct_cpu_v5_fine4
train:
  grid_refine: 4
