# v5: the shipped recipe (ct_cpu_v4_student, same autoencoder latents) with a guidance
# interval: the CFG-format target only for t_i <= 0.6, vanilla consistency training above.
# Kynkaenniemi et al. 2024 guide in sigma_EDM (0.28, 5.42]; here t = 0.6 is sigma_EDM ~ 5.
# Measured on the shipped model: at t = 1 and omega 4 the clamp cuts 83% of the target's
# coordinates, and 8 seeds of one prompt give latents with std 0.09 against 0.45 among the
# label's real motions.
base: ct_cpu_v4_student.yaml
name: ct_cpu_v5_gi
train:
  cfg_t_max: 0.6
