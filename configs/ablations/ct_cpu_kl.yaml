# Ablation: KL-VAE latents instead of quantized ones.
base: ct_cpu.yaml
name: ct_cpu_kl
ae_run: runs/ae_cpu_kl
train:
  max_steps: 1500
  max_minutes: 25
