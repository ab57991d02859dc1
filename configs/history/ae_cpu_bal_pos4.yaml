# Probe (killed at 2,700 steps): ae_cpu_bal with the root-relative joint positions (the features MPJPE measures) weighted
# 4x in the feature loss (56% of it instead of 24%).
base: ae_cpu_bal.yaml
name: ae_cpu_bal_pos4
train:
  position_weight: 4.0
