# ct_cpu_v7_ae6 (2026-12-13): ct_cpu_v7's weights as they are (zero steps), decoded by ae_cpu_v6, whose decoder
# was trained on with half of every batch normal- or elderly-style waves. Its frozen encoder is
# ae_cpu_v4's, so the latents (and the cluster values rebuilt from them) equal ct_cpu_v7's.
# The shipped model: FID 0.0048 at NFE 2, labels 19 / 22 of 24 at 4 s / at their
# lengths, elderly waves 5.1 swings (real 5.2). Export: mlct export --run runs/ct_cpu_v7_ae6
base: ct_cpu_v7.yaml
name: ct_cpu_v7_ae6
ae_run: runs/ae_cpu_v6
train:
  init_from: runs/ct_cpu_v7
  max_steps: 0
