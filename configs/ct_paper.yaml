# The authors' denoiser size (9 layers, 512 wide, 8 heads, ff 2048) with the paper's fixed omega = 4
# and lr 1e-4; needs a GPU.
name: ct_paper
ae_run: runs/ae_paper
model:
  width: 512
  layers: 9
  heads: 8
  ff: 2048
  omega_input: false
  cluster_guidance: true
train:
  batch_size: 256
  lr: 0.0001
  max_steps: 200000
  omega_sampling: false
  omega: 4.0
  cluster_k: 512
  threads: 8
