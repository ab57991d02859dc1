# ct_cpu_v5 (2026-12-13): the shipped recipe (ct_cpu_v4_student) on the latents of ae_cpu_v4, the v3
# autoencoder trained 55 minutes longer (its reconstructed waves swing for longer).
base: ct_cpu_v4_student.yaml
name: ct_cpu_v5
ae_run: runs/ae_cpu_v4
