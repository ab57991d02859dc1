# Probe: ae_cpu with sinusoidal decoder queries (model.decoder_queries), one thread, same schedule.
base: ae_cpu.yaml
name: ae_cpu_sinq
model:
  decoder_queries: sinusoid
train:
  threads: 1
  max_minutes: 15
