# Probe (killed at 1,700 steps): ae_cpu_v2 with balanced sampling by action (power 0.5). Reconstructions of Bandai's
# dataset-1 gestures (2-26 clips each) are not recognised even on training motions with
# ae_cpu_v2 (found while making v3): the autoencoder sees them ~5% of the time.
base: ae_cpu_v2.yaml
name: ae_cpu_bal
train:
  balance: 0.5
  balance_by: action
  max_minutes: 11
