# ct_cpu at the ablations' budget, so rows compare like with like.
base: ct_cpu.yaml
name: ct_cpu_short
train:
  max_steps: 1500
  max_minutes: 25
