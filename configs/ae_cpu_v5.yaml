# Session 6: ae_cpu_v4 fine-tuned with the joint velocities weighted 8x (30% of the feature loss
# instead of 5%). ae_cpu_v4 reconstructs Bandai's "normal" and "elderly" waves (0.2 m swings) as a
# hand held up, and a stage-2 model cannot wave from latents that do not; the style-less prompt
# "a person waves both hands" is the normal style. About 42 minutes on one thread.
base: ae_cpu.yaml
name: ae_cpu_v5
train:
  init_from: runs/ae_cpu_v4
  velocity_weight: 8.0
  lr: 0.0001
  warmup_steps: 200
  max_steps: 12000
  max_minutes: 42
  threads: 1
