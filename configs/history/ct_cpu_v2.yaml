# Stage 2 of the v2 models (shipped 2026-12-13 until v3): ct_cpu_bal's recipe (action-balanced sampling, K = 512)
# on the v2 autoencoder (ae_cpu at lr 2e-4, corpus where every action has a train clip).
base: ct_cpu_bal.yaml
name: ct_cpu_v2
ae_run: runs/ae_cpu_v2
train:
  max_steps: 7500
  max_minutes: 40
