# ae_cpu_v6_refit (2026-12-20): a new encoder fitted to ae_cpu_v6's frozen decoder (the shipped
# decoder.fp32.onnx). The browser ships only the decoder, so a stage-2 retraining that starts from
# the shipped models (`mlct runs-from-models`) needs an encoder whose latents that decoder reads:
# the encoder trains from its initial weights against the frozen decoder, with stage 1's loss.
# Made with `mlct runs-from-models --out runs/v7_from_models` (from public/models), then
# `mlct train-ae --config ae_cpu_v6_refit --out runs/ae_cpu_v6_refit`.
# Result: 9,000 steps in 44 min (two threads): test MPJPE 27.0 mm, global 148.9 mm (ae_cpu_v6 with
# its own encoder: 27.3 / 154.8; bench/ae.md); its latents' cluster means point the way the shipped
# ones do (cosine median 0.97 against 0.16 for unrelated clusters), so a stage-2 warm start fits.
# The latents of ct_cpu_ict (2026-12-25) come from a shorter fit: 4,800 steps of this schedule, then
# resumed with --set train.max_steps=6000 (the cosine laid over 6,000 from there): best val MPJPE 27.2 mm.
base: ae_cpu_v6.yaml
name: ae_cpu_v6_refit
train:
  init_from: runs/v7_from_models/ae
  freeze_encoder: false
  freeze_decoder: true
  oversample: []
  lr: 0.0003
  warmup_steps: 200
  max_steps: 9000
  max_minutes: 45
  eval_every: 500
  threads: 2
