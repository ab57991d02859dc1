# Session 7: ae_cpu_v5_half's decoder trained on with half of every batch normal- or elderly-style
# waves. ae_cpu_v5_half brought the normal waves back but still reconstructs elderly waves as
# hands held up (1.5 swings against the real 5.2 for wave-both-hands, `mlct bench-styles`). The
# encoder stays frozen (ae_cpu_v4's, bit-identical latents), so ct_cpu_v6 samples for this
# decoder unchanged.
base: ae_cpu_v5_half.yaml
name: ae_cpu_v6
train:
  init_from: runs/ae_cpu_v5_half
  oversample: ["action=wave-*", "style=normal", "style=elderly"]
  oversample_share: 0.5
  max_steps: 8000
  max_minutes: 40
