base: ae_cpu.yaml
name: ae_cpu_kl
model:
  kind: kl
train:
  max_steps: 1500
  max_minutes: 20
