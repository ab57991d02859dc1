# ae_cpu_v6_refit (2026-12-20): a new encoder fitted to ae_cpu_v6's frozen decoder (the shipped
# decoder.fp32.onnx). The browser ships only the decoder, so a stage-2 retraining that starts from
# the shipped models (`mlct runs-from-models`) needs an encoder whose latents that decoder reads:
# the encoder trains from its initial weights against the frozen decoder, with stage 1's loss.
# In a rebuild from the data, init_from is ae_cpu_v6 itself (chain.yaml): its encoder is then
# trained on, not fitted from scratch.
base: ae_cpu_v6.yaml
name: ae_cpu_v6_refit
train:
  init_from: runs/ae_cpu_v6
  freeze_encoder: false
  freeze_decoder: true
  oversample: []
  lr: 0.0003
  warmup_steps: 200
  max_steps: 9000
  max_minutes: 45
  eval_every: 500
  threads: 2
