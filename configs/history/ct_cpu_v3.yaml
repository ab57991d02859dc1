# The shipped stage 2 (session 3): ct_cpu_v2's recipe (action-balanced sampling, K = 512) on the
# session-3 autoencoder (ae_cpu: positions x16, root x20, action-balanced), on two threads.
base: ct_cpu_v2.yaml
name: ct_cpu_v3
ae_run: runs/ae_cpu_v3
train:
  max_steps: 14000  # constant lr after warm-up: the 38-minute budget decides where it stops
  max_minutes: 38
  threads: 2
