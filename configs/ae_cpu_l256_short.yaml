base: ae_cpu.yaml
name: ae_cpu_l256_short
train:
  max_steps: 1500
  max_minutes: 20
