base: ae_cpu.yaml
name: ae_cpu_l1024
model:
  levels: 1024
train:
  max_steps: 1500
  max_minutes: 20
