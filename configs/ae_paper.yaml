# The paper's autoencoder (MLCT section 5.1): n=4 tokens x d=256, 7+7 layers, 8 heads, ff 1024.
# Needs a GPU for a useful run.
name: ae_paper
data: data/bandai-hml
model:
  feature_dim: 263
  max_frames: 196
  latent_tokens: 4
  latent_dim: 256
  width: 256
  layers: 7
  heads: 8
  ff: 1024
  dropout: 0.1
  downsample: 1
  kind: quantized
  levels: 256
train:
  batch_size: 128
  lr: 0.0001
  warmup_steps: 1000
  max_steps: 100000
  lambda_joints: 0.001
  eval_every: 2000
  ckpt_every: 1000
