# K sweep (the paper's Table 8) on the 1,500-step budget; K = 128 is ct_cpu_short itself.
base: ct_cpu_short.yaml
name: ct_cpu_short_k32
train:
  cluster_k: 32
