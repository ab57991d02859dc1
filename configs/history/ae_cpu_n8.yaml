# Probe: ae_cpu with 8 latent tokens of 128 dims (more query tokens to gather a periodic motion's phase).
base: ae_cpu.yaml
name: ae_cpu_n8
model:
  latent_tokens: 8
  latent_dim: 128
train:
  threads: 1
  max_minutes: 15
