# ct_cpu_v4_student without clustering guidance: does the reference latent (the mean latent of the
# caption's cluster, which the denoiser can copy) pull samples towards a phase-averaged mean?
base: ct_cpu_v4_student.yaml
name: ct_cpu_v4_student_nocluster
model:
  cluster_guidance: false
