# Stage 2 sized for a 2-core CPU: about 35 minutes on one thread.
# omega is an input, drawn per example from [omega_min, omega_max]: one network serves the slider.
name: ct_cpu
ae_run: runs/ae_cpu
model:
  width: 192
  layers: 4
  heads: 4
  ff: 768
  omega_input: true
  omega_max: 8.0
  cluster_guidance: true
  parameterization: consistency
train:
  method: consistency
  batch_size: 128
  lr: 0.0002
  warmup_steps: 200
  max_steps: 3500
  max_minutes: 35
  ema: 0.995
  huber_c: 0.001
  cfg_target: true
  uncond_loss: true
  omega_sampling: true
  omega_min: 0.0
  omega_max: 8.0
  omega: 4.0
  cluster_k: 128
  cluster_scale: 20.0
  eval_every: 500
  ckpt_every: 200
  threads: 1
