# ct_cpu_v6 (2026-12-13): ct_cpu_v5 (the shipped recipe on ae_cpu_v4's latents, 7,279 steps) trained on for
# 40 more minutes (one thread; 6,431 steps), now decoded by ae_cpu_v5_half: ae_cpu_v4's frozen
# encoder (the same latents, bit for bit) with a decoder grown to 6 layers that keeps the small
# fast waves of Bandai's normal style. A warm start: ct_cpu_v5's weights, a fresh optimizer; the
# cluster dictionary is rebuilt from ae_cpu_v5_half's latents, which equal ae_cpu_v4's, so its
# values are ct_cpu_v5's. Shipped 2026-12-13 until ct_cpu_v7_ae6.
base: ct_cpu_v5.yaml
name: ct_cpu_v6
ae_run: runs/ae_cpu_v5_half
train:
  init_from: runs/ct_cpu_v5
  max_minutes: 40
  threads: 1
