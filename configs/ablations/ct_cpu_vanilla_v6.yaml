# Ablation: vanilla consistency training (no CFG-format target) on the ae_cpu_v6_refit latents,
# same budget as ct_cpu_short_v6.
base: ct_cpu_short_v6.yaml
name: ct_cpu_vanilla_v6
train:
  cfg_target: false
