# Probe: ae_cpu with a temporal stride of 8 in the conv stem (and sinusoidal decoder queries):
# the convolutions carry the fast detail (gait, waving) that ae_cpu's 49 frame tokens average out.
base: ae_cpu.yaml
name: ae_cpu_ds8
model:
  downsample: 8
  decoder_queries: sinusoid
train:
  threads: 1
  max_minutes: 15
