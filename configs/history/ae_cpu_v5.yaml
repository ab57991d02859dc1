# v6: ae_cpu_v4's encoder, frozen, with a decoder grown from 3 to 6 layers so that it keeps
# the small fast waves. ae_cpu_v4 reconstructs Bandai's normal-style waves (a 12 cm side-to-side
# swing of the wrists, 2 per second) as hands held up: 2.7 swings against the real 10.3 on the
# test split (`mlct bench styles`), elderly waves 1.3 against 4.7. The style-less prompt "a person
# waves both hands" is the normal style (its captions carry no style word), so no stage-2 model
# could wave for it.
# Probes from ae_cpu_v4, whole autoencoder trained: the joint velocities weighted 8x (4,500 steps:
# normal waves 2.4 swings), with a smooth-L1 beta of 0.25 (2,500 steps: 2.4), a quarter of every
# batch normal or elderly waves (1,500 steps: 2.7), half of every batch normal waves (1,850: 2.9).
# Fine-tuned on the normal waves alone it swings 4.5 times after 300 steps; its decoder alone,
# on the frozen encoder's latents, 4.6 after 300 and 6.1 after 600. So the latents hold the waves
# but the decoder learns them beside the rest of the corpus only slowly, as the v2 decoder
# learned walks only after 14,500 steps (decoder alone, half normal waves and half normal raises:
# 5.8 after 600 steps; half normal waves and half anything: 2.9 after 600, 3.4 after 1,200).
# The grown layers start as the identity; the frozen encoder keeps the latents bit-identical, so
# ct_cpu_v5 (trained on ae_cpu_v4's latents) samples for this decoder unchanged.
# This config (a quarter of every batch normal waves) was stopped at 1,450 steps (2.7 swings);
# ae_cpu_v5_half.yaml, with half, is the run that trained: 10,000 steps in 49 minutes on one
# thread, normal waves 6.0 swings, test MPJPE 27.6 mm (ae_cpu_v4: 28.0).
base: ae_cpu.yaml
name: ae_cpu_v5
model:
  decoder_layers: 6
train:
  init_from: runs/ae_cpu_v4
  freeze_encoder: true
  velocity_weight: 8.0
  oversample: ["action=wave-*", "style=normal"]
  oversample_share: 0.25
  lr: 0.0001
  warmup_steps: 200
  max_steps: 10000
  max_minutes: 35
  threads: 1
