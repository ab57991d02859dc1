# Ablation: no clustering guidance on the ae_cpu_v6_refit latents, same budget as ct_cpu_short_v6.
base: ct_cpu_short_v6.yaml
name: ct_cpu_nocluster_v6
model:
  cluster_guidance: false
