# ct_cpu_v8_grammar_only (2026-12-20): ct_cpu_v8 with one of its three switches: the caption-grammar
# pool (half of every batch's captions), without the embedding mixing and the noise, so that the two
# runs together say what the grammar captions alone do to typed wording.
# Result (not shipped): 5,331 steps in 42 min (two threads). Selection prompts, own embedding, PyTorch
# fp32 (bench/prompts.md): 0.747 against v8's 0.718 (paired +0.028, interval -0.003 to +0.062).
base: ct_cpu_v8.yaml
name: ct_cpu_v8_grammar_only
train:
  emb_mix: 0.0
  emb_noise: 0.0
  max_minutes: 42
