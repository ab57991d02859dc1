base: ae_cpu_v2.yaml
name: ae_cpu_l64
model:
  levels: 64
train:
  lr: 0.0004  # the rows in bench/ae.md were trained at the v1 rate
  max_steps: 1500
  max_minutes: 20
