# ct_cpu_v7 (2026-12-13): ct_cpu_v6 trained on for 40 more minutes (one thread), a warm start as ct_cpu_v6 was
# from ct_cpu_v5: its weights, a fresh optimizer, the cluster values of the same latents
# (ae_cpu_v4's frozen encoder, bit for bit, in every autoencoder since). ct_cpu_v6's 40 minutes
# took FID 0.0052 -> 0.0049 and the labels recognised at their lengths 21 -> 22 of 24.
# Result: 6,415 steps in 40 min; FID 0.0052 (no gain), labels 20 / 22 of 24 at 4 s / at their
# lengths (ct_cpu_v6: 19 / 22). Shipped decoded by ae_cpu_v6 (ct_cpu_v7_ae6.yaml).
base: ct_cpu_v6.yaml
name: ct_cpu_v7
ae_run: runs/ae_cpu_v5_half
train:
  init_from: runs/ct_cpu_v6
  max_minutes: 40
  threads: 1
