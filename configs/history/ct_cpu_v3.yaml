# Stage 2 of the v3 models (shipped 2026-12-13 until v4): ct_cpu_v2's recipe (action-balanced sampling, K = 512) on the
# v3 autoencoder (ae_cpu: positions x16, root x20, action-balanced), on two threads.
base: ct_cpu_v2.yaml
name: ct_cpu_v3
ae_run: runs/ae_cpu_v3
train:
  max_steps: 14000  # constant lr after warm-up: the 38-minute budget decides where it stops
  max_minutes: 38
  threads: 2
