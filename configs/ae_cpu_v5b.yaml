# Session 6 probe next to ae_cpu_v5: velocities weighted 16x (46% of the feature loss) and a
# smooth-L1 beta of 0.25, closer to L1, which pushes small errors as hard as large ones.
base: ae_cpu_v5.yaml
name: ae_cpu_v5b
train:
  velocity_weight: 16.0
  feature_beta: 0.25
