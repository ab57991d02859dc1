# Probe: ae_cpu with smooth-L1 beta 0.05 on the normalised features (close to L1).
base: ae_cpu.yaml
name: ae_cpu_beta
train:
  feature_beta: 0.05
  threads: 1
  max_minutes: 15
