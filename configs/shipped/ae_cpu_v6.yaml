# ae_cpu_v6 (2026-12-13): ae_cpu_v5_half's decoder trained on with half of every batch normal- or elderly-style
# waves. ae_cpu_v5_half brought the normal waves back but still reconstructs elderly waves as
# hands held up (1.5 swings against the real 5.2 for wave-both-hands, `mlct bench styles`). The
# encoder stays frozen (ae_cpu_v4's, bit-identical latents), so ct_cpu_v6 samples for this
# decoder unchanged.
# Result: 8,000 steps in 40 min on one thread (beside a stage-2 run); test MPJPE 27.3 mm
# (ae_cpu_v5_half 27.6), global 154.8 mm (155.4); elderly wave-both/left/right swings 4.9 / 2.8 /
# 2.2 (ae_cpu_v5_half 1.5 / 1.2 / 1.0, real 5.2 / 4.7 / 4.5); latents bit-identical. The shipped
# decoder (ct_cpu_v7_ae6). Probes from ae_cpu_v5_half before it: this config at 600 steps, elderly
# 1.7 swings; elderly waves alone at 400 steps, 4.0 / 2.7 / 1.6 (so the latents hold them).
base: ae_cpu_v5_half.yaml
name: ae_cpu_v6
train:
  init_from: runs/ae_cpu_v5_half
  oversample: ["action=wave-*", "style=normal", "style=elderly"]
  oversample_share: 0.5
  max_steps: 8000
  max_minutes: 40
