# Probe (killed at 1,200 steps): ae_cpu_bal with the root-relative joint positions weighted 16x (84% of the feature loss).
base: ae_cpu_bal.yaml
name: ae_cpu_bal_pos16
train:
  position_weight: 16.0
