# The shipped stage 2 (session 2): ct_cpu_bal's recipe (action-balanced sampling, K = 512)
# on the session-2 autoencoder (ae_cpu at lr 2e-4, corpus where every action has a train clip).
base: ct_cpu_bal.yaml
name: ct_cpu_v2
ae_run: runs/ae_cpu_v2
train:
  max_steps: 7500
  max_minutes: 40
