# The MLD-style latent diffusion baseline: same backbone and latents, eps prediction, DDIM sampling.
base: ct_cpu.yaml
name: ld_cpu
model:
  parameterization: eps
  omega_input: false
train:
  method: diffusion
  omega_sampling: false
  omega: 4.0
  max_steps: 2500
  max_minutes: 30
