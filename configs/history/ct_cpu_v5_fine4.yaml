# ct_cpu_v5 on a 4x finer consistency grid (97 points; the sampler keeps the 25-point grid,
# which is every 4th training point).
base: ct_cpu_v5.yaml
name: ct_cpu_v5_fine4
train:
  grid_refine: 4
