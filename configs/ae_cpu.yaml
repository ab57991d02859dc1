# Stage 1 sized for a 2-core CPU: 55 minutes on two threads (bench/ae.md says what it reaches;
# runs/ae_cpu_v3 ran 1,800 steps under max_steps 18000, then resumed with this one;
# configs/shipped/chain.yaml rebuilds it that way).
# lr 2e-4: at 1,000 steps it gave 69.9 mm val MPJPE against 80.3 mm at 4e-4 (a probe of the v2 models).
# Temporal stride 4 in the conv stem keeps the transformer at <= 49 tokens per motion.
# Why the v3 recipe (probes at equal steps, val MPJPE at step 1,000: ae_cpu_v2 73.4 mm, +balance 79.3,
# +balance +positions x4 66.3, +balance +positions x16 62.5):
# - position_weight 16: the root-relative joint positions, which MPJPE measures, are 84% of the
#   feature loss instead of 24% (the 6D rotations, half the dims, are never used downstream:
#   BVH, glTF and the browser fit rotations to positions);
# - root_weight 20: keeps the trajectory (turns, walking back) from drowning under the positions;
# - balance 0.5 by action: ae_cpu_v2's reconstructions of the rare gestures (punch, kick, dash,
#   bye, ...) are not recognised even on training motions; this draws them 20% of the time.
# ae_cpu_v4 (the shipped encoder since v5): runs/ae_cpu_v3 trained on for 55 more minutes on one thread
# (28.0 mm test MPJPE against 31.2; its reconstructed waves keep swinging past the first 1.5 s):
#   cp -r runs/ae_cpu_v3 runs/ae_cpu_v4 && rm runs/ae_cpu_v4/latents.npz
#   mlct train-ae --config ae_cpu --out runs/ae_cpu_v4 \
#     --set train.max_steps=40000 train.max_minutes=110 train.threads=1
# (the cosine schedule is stretched to 40,000 steps, so the learning rate jumps from 2.1e-5 back to 9.1e-5.)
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
  max_steps: 24000
  max_minutes: 55
  lambda_joints: 0.001
  root_weight: 20.0
  position_weight: 16.0
  balance: 0.5
  balance_by: action
  eval_every: 500
  ckpt_every: 100
  threads: 2
