# ct_cpu with action-balanced sampling and K = 512 (the K sweep's best): Bandai's
# dataset-1 gestures (~15 clips each against ~400 for the hand raises) are drawn often enough
# to be learned. train.balance is the power on the action count (0 = uniform, 1 = flat):
# 0.5 draws dataset-1 20% of the time instead of 6% (caption clusters barely move it: 8%).
base: ct_cpu.yaml
name: ct_cpu_bal
train:
  balance: 0.5
  balance_by: action
  cluster_k: 512
  max_steps: 7500
  max_minutes: 45
