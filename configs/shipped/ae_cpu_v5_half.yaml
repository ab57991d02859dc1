# ae_cpu_v5_half (2026-12-13): ae_cpu_v5 with half of every batch normal-style waves instead of a quarter; the
# stage-1 run that trained (ae_cpu_v5.yaml says why). 10,000 steps, 49 minutes on one thread:
# test MPJPE 27.6 mm (ae_cpu_v4 28.0), global 155 mm (171); test normal waves swing 6.0 times
# (ae_cpu_v4 2.7, real 10.3). Ran 4,400 steps under max_minutes 35, then resumed with
#   mlct train-ae --config ae_cpu_v5_half --out runs/ae_cpu_v5_half --set train.max_minutes=60
base: ae_cpu_v5.yaml
name: ae_cpu_v5_half
train:
  oversample_share: 0.5
