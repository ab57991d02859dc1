# The cpu stage-2 recipe, and the shipped model from 2026-12-13 until ct_cpu_v6: 8,633 steps in 55 minutes on one thread.
# ct_cpu_v4 with the consistency target evaluated by the stop-gradient online network instead of
# the EMA (iCT, Song & Dhariwal 2023: the EMA teacher slows and biases training from data alone).
# Sampling still uses the EMA weights.
base: ct_cpu_v4.yaml
name: ct_cpu_v4_student
train:
  target_network: student
