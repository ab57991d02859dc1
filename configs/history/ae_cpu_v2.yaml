# The v2 cpu recipe, kept so that its rows (bench/ae.md: ae_cpu_v2) and the ablations based
# on it stay reproducible after ae_cpu.yaml moved on: uniform sampling, unweighted feature loss.
base: ae_cpu.yaml
name: ae_cpu  # as in runs/ae_cpu_v2/config.json, so that run resumes under this file
train:
  max_steps: 11000
  max_minutes: 60
  root_weight: 1.0
  position_weight: 1.0
  balance: 0.0
  threads: 1
