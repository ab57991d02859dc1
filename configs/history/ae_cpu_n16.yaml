# Probe: ae_cpu with 16 latent tokens of 64 dims (more query tokens to gather a periodic motion's phase).
base: ae_cpu.yaml
name: ae_cpu_n16
model:
  latent_tokens: 16
  latent_dim: 64
train:
  threads: 1
  max_minutes: 15
