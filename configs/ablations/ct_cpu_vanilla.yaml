# Ablation: vanilla consistency training (no CFG-format target), same budget as ct_cpu_short.
base: ct_cpu.yaml
name: ct_cpu_vanilla
train:
  cfg_target: false
  max_steps: 1500
  max_minutes: 25
