# Probe: ae_cpu_v2 with the 4 root features weighted 20x in the feature loss (24% of it instead of
# 1.5%). The v1 and v2 autoencoders lose most of the trajectory's turn (bench/ae.md, turn error),
# which is why generated "walk and turn" / "walk backwards" motions walk straight ahead.
# Same schedule as ae_cpu, stopped by the 20-minute budget, so its val log compares step by step.
base: ae_cpu_v2.yaml
name: ae_cpu_root20
train:
  root_weight: 20.0
  max_minutes: 20
