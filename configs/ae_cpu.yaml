# Stage 1 sized for a 2-core CPU shared with other work: about 45 minutes (bench/ae.md says what it reaches).
# Temporal stride 4 in the conv stem keeps the transformer at <= 49 tokens per motion.
name: ae_cpu
data: data/bandai-hml
model:
  feature_dim: 263
  max_frames: 196
  latent_tokens: 4
  latent_dim: 128
  width: 128
  layers: 3
  heads: 4
  ff: 512
  dropout: 0.0
  downsample: 4
  kind: quantized
  levels: 256
train:
  batch_size: 32
  lr: 0.0004
  warmup_steps: 200
  max_steps: 4500
  max_minutes: 45
  lambda_joints: 0.001
  eval_every: 500
  ckpt_every: 100
  threads: 1
