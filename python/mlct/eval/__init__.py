"""Evaluation: the text-motion retrieval evaluator, the Guo et al. metrics and physical plausibility,
AITS timing, the protocols, and the benchmarks that `mlct bench NAME` runs (benches.py registers
them). Training and inference import nothing from here; the apps' own benchmarks (the gallery, the
timeline joins) read only its settings and measures."""
