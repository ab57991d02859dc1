# Session 6: ct_cpu_v5 (the shipped recipe on ae_cpu_v4's latents, 7,279 steps) trained on for
# 50 more minutes on the latents of ae_cpu_v5, the autoencoder that keeps the small fast waves of
# Bandai's normal style. A warm start: ct_cpu_v5's weights, a fresh optimizer, and the cluster
# dictionary rebuilt (same k-means keys, the new latents' means as values).
base: ct_cpu_v5.yaml
name: ct_cpu_v6
ae_run: runs/ae_cpu_v5
train:
  init_from: runs/ct_cpu_v5
  max_minutes: 50
  threads: 2
