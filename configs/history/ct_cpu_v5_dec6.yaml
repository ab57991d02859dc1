# v6: ct_cpu_v5's weights as they are (zero steps), paired with ae_cpu_v5_half, whose
# frozen encoder gives ae_cpu_v4's latents bit for bit and whose grown decoder keeps the small
# fast waves. It isolates what the decoder changes; ct_cpu_v6 trains the same start on.
base: ct_cpu_v5.yaml
name: ct_cpu_v5_dec6
ae_run: runs/ae_cpu_v5_half
train:
  init_from: runs/ct_cpu_v5
  max_steps: 0
