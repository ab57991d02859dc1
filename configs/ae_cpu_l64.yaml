base: ae_cpu.yaml
name: ae_cpu_l64
model:
  levels: 64
train:
  max_steps: 1500
  max_minutes: 20
