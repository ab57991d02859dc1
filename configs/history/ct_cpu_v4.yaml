# v4: ct_cpu_v3's recipe with a truly unconditional branch. S(x_t, t, empty) gets the
# empty prompt's clustering-guidance reference (what "" sees at inference) instead of the
# caption's own, so the CFG-format target (1 + omega) x - omega S(x_t, t, empty) pushes away from
# the unconditional prediction rather than from a near-copy of the conditional one.
base: ct_cpu_v3.yaml
name: ct_cpu_v4
train:
  uncond_reference: empty
  max_steps: 30000  # the 55-minute budget decides where it stops
  max_minutes: 55
  threads: 1
