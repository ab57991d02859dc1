# ct_cpu_short (the full method at the ablations' 1,500-step budget) on the latents of
# ae_cpu_v6_refit (the encoder fitted to the shipped decoder): the reference row for
# ct_cpu_vanilla_v6 and ct_cpu_nocluster_v6, which differ from it in one switch each.
base: ct_cpu_short.yaml
name: ct_cpu_short_v6
ae_run: runs/ae_cpu_v6_refit
