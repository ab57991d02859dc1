# ae_cpu_v6_refit_waves (2026-12-25): ae_cpu_v6_refit with the waves oversampled as the shipped
# decoder was trained (half of every batch). Why: through the motion recogniser the shipped
# decoder's reconstructions from ae_cpu_v6_refit's latents are read as waves only 0.48-0.57 of the
# time (real waves 1.00; `mlct bench pairs --ae-run`, bench/pairs.md): an encoder fitted without
# them keeps the raised hand and loses the swing, and a stage 2 trained on its latents cannot wave.
base: ae_cpu_v6_refit.yaml
name: ae_cpu_v6_refit_waves
train:
  oversample: ["action=wave-*"]
  oversample_share: 0.5
  max_steps: 6000
  threads: 1
