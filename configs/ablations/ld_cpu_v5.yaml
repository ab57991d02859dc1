# v5: the latent-diffusion baseline (MLD setting) on the same latents, backbone, clustering
# dictionary (K = 512), action balancing and budget (55 min, one thread) as ct_cpu_v5, so the
# benchmark compares like with like (ld_cpu was trained on the v1 latents for 7 minutes).
base: ct_cpu_v5.yaml
name: ld_cpu_v5
model:
  parameterization: eps
  omega_input: false
train:
  method: diffusion
  omega_sampling: false
  omega: 4.0
  uncond_reference: prompt  # consistency-training switches: back to their defaults
  target_network: ema
