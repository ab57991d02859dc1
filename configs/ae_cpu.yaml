# Stage 1 sized for a 2-core CPU: about 60 minutes on one thread (bench/ae.md says what it reaches).
# lr 2e-4: at 1,000 steps it gave 69.9 mm val MPJPE against 80.3 mm at 4e-4 (session 2 probe).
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
  lr: 0.0002
  warmup_steps: 200
  max_steps: 11000
  max_minutes: 60
  lambda_joints: 0.001
  eval_every: 500
  ckpt_every: 100
  threads: 1
