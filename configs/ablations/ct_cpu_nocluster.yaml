# Ablation: no clustering guidance.
base: ct_cpu.yaml
name: ct_cpu_nocluster
model:
  cluster_guidance: false
train:
  max_steps: 1500
  max_minutes: 25
