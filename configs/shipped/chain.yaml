# The shipped models (public/models/, ct_cpu_v7_ae6 of 2026-12-13), rebuilt from the Bandai Namco
# BVH by `mlct rebuild --source <the dataset>`, step by step in this order, from the repository
# root. A step whose result is already there is skipped; a killed step resumes from its last
# checkpoint when `mlct rebuild` runs again.
#
# The original runs were stopped by wall-clock budgets (train.max_minutes) on a 2-core CPU. Each
# training step here names the step count its original run reached instead, with the budget off,
# so any machine trains the same number of steps; stage 1's cosine schedule is laid out over
# max_steps, so where an original run was resumed with a longer max_steps the chain does the same
# in two steps (train.stop_at_step ends a step without touching the schedule). About 5 h 40 min
# of training on such a CPU in all, then the evaluator (~9 min) and the export with its label table.
steps:
  - name: corpus
    command: prepare-data
    out: data/bandai-hml

  # stage 1: the autoencoder. ae_cpu_v3 (55 min, 2 threads), then trained on as ae_cpu_v4.
  - name: ae_cpu_v3 (first 1,800 steps)
    command: train-ae
    config: ae_cpu
    out: runs/ae_cpu_v3
    set: {train.max_steps: 18000, train.stop_at_step: 1800, train.max_minutes: 0}
  - name: ae_cpu_v3
    command: train-ae
    config: ae_cpu
    out: runs/ae_cpu_v3
    set: {train.max_steps: 24000, train.stop_at_step: 22781, train.max_minutes: 0}
  - name: ae_cpu_v4 (ae_cpu_v3 trained on, the shipped encoder)
    command: train-ae
    config: ae_cpu
    copy_from: runs/ae_cpu_v3
    out: runs/ae_cpu_v4
    set: {train.max_steps: 40000, train.stop_at_step: 34674, train.max_minutes: 0, train.threads: 1}
  # its frozen encoder with a 6-layer decoder trained for the small fast waves, then the shipped decoder
  - name: ae_cpu_v5_half
    command: train-ae
    config: ae_cpu_v5_half
    out: runs/ae_cpu_v5_half
    set: {train.max_minutes: 0}
  - name: ae_cpu_v6 (the shipped decoder)
    command: train-ae
    config: ae_cpu_v6
    out: runs/ae_cpu_v6
    set: {train.max_minutes: 0}
  # the latents; the three encoders are one (frozen), so the three files are equal
  - name: latents of ae_cpu_v4
    command: encode
    run: runs/ae_cpu_v4
  - name: latents of ae_cpu_v5_half
    command: encode
    run: runs/ae_cpu_v5_half
  - name: latents of ae_cpu_v6
    command: encode
    run: runs/ae_cpu_v6

  # stage 2: latent consistency training (constant learning rate after warm-up), then two warm starts
  - name: ct_cpu_v5
    command: train-ct
    config: ct_cpu_v5
    out: runs/ct_cpu_v5
    set: {train.max_steps: 7279, train.max_minutes: 0}
  - name: ct_cpu_v6
    command: train-ct
    config: ct_cpu_v6
    out: runs/ct_cpu_v6
    set: {train.max_steps: 6431, train.max_minutes: 0}
  - name: ct_cpu_v7
    command: train-ct
    config: ct_cpu_v7
    out: runs/ct_cpu_v7
    set: {train.max_steps: 6415, train.max_minutes: 0}
  - name: ct_cpu_v7_ae6 (ct_cpu_v7 decoded by ae_cpu_v6, zero steps)
    command: train-ct
    config: ct_cpu_v7_ae6
    out: runs/ct_cpu_v7_ae6
    set: {train.max_minutes: 0}

  # the evaluator: the benches (mlct bench) recognise motions with it, and export chooses the label table's anchors
  # with it (mlct label-table; docs/TEXT.md); ~9 min
  - name: evaluator
    command: train-evaluator
    out: runs/evaluator

  - name: export
    command: export
    run: runs/ct_cpu_v7_ae6
