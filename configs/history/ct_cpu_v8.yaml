# ct_cpu_v8 (2026-12-20): the shipped denoiser (ct_cpu_v7_ae6, read back from its export by
# `mlct runs-from-models`) trained on for typed wording: half of every batch's captions come from
# the caption grammar (200 sentences per (action, style), python/mlct/data/caption_grammar.json),
# half of the embeddings are mixed with another caption of the same motion, and all carry a little
# Gaussian noise (mlct.train.caption_pool says why). The latents are those of ae_cpu_v6_refit, an
# encoder fitted to the shipped decoder, so the cluster values are rebuilt from them.
# Result (not shipped): 5,457 steps in 45 min (two threads). On the selection prompts (bench/prompts.md)
# its own-embedding share is 0.718 in PyTorch and 0.675 as int8 ONNX (v7: 0.687), and with its own
# recalibrated label table 0.755 (v7: 0.830; the calibration's anchors perform their action 0.950 of
# the time, v7's 0.973): 45 minutes of this recipe do not make the denoiser follow typed wording.
base: ct_cpu_v7.yaml
name: ct_cpu_v8
ae_run: runs/ae_cpu_v6_refit
train:
  init_from: runs/v7_from_models/ct
  grammar_captions: 200
  grammar_share: 0.5
  emb_mix: 0.5
  emb_noise: 0.02
  max_steps: 30000
  max_minutes: 45
  threads: 2
