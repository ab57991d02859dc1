# ct_cpu_ict: stage 2 by the improved consistency-training recipe (Song & Dhariwal 2023, "Improved
# techniques for training consistency models"), on the shipped model's architecture (so the
# browser's latency and download stay as they are) and the shipped decoder's latents.
# What changes against ct_cpu_v4_student (the shipped chain's recipe), and why:
# - discretisation ict: the training grid doubles from 10 to 1,280 intervals over 100,000 steps
#   (8 stages of 12,500), where the shipped models trained on a fixed 25-point grid: a coarse grid's
#   consistency target is close to the data sample itself, which pulls the model towards the
#   posterior mean; more sampler steps then only add drift (docs/RESULTS.md, "more NFE");
# - time_sampling lognormal (mean -1.1, std 2.0 over sigma_t / alpha_t) with iCT's 1/dsigma weights;
# - the vector pseudo-Huber distance with iCT's c = 0.00054 sqrt(4 x 128) = 0.0122;
# - the EMA (for sampling only; the teacher is the student) at 0.999 for the longer run;
# - balance 0.75 by action: a motion of the rarest action (respond: one window and its mirror) is
#   drawn 81 times as often as one of the most common (train-ct prints the ratio).
# The CFG-format target inside training, omega as an input, clustering guidance (k = 512) and the
# unconditional branch's empty reference stay. About 9 h on one thread of a 2-core CPU; it
# checkpoints every 200 steps and resumes exactly (mlct train-ct --config ct_cpu_ict --out DIR again).
# Latents: an encoder fitted to the shipped decoder with the waves oversampled as the decoder was
# trained (configs/history/ae_cpu_v6_refit_waves.yaml; without that the waves lose their swing),
# then `mlct encode --refine-steps 100`: each latent refined through the frozen decoder
# (mlct.train.refine; the encoder's own latents decode the waves as waves about half the time).
base: ct_cpu_v4_student.yaml
name: ct_cpu_ict
ae_run: runs/ae_cpu_v6_refit_waves
latents: runs/ae_cpu_v6_refit_waves/latents_refined.npz
train:
  discretisation: ict
  n_start: 10
  n_end: 1280
  curriculum_steps: 100000
  time_sampling: lognormal
  lognormal_mean: -1.1
  lognormal_std: 2.0
  huber_norm: vector
  huber_c: 0.0122
  loss_weight: dsigma
  ema: 0.999
  balance: 0.75
  max_steps: 100000
  max_minutes: 0
  eval_every: 2500
  ckpt_every: 200
  threads: 1
