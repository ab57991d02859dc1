"""Evaluation: a text-motion retrieval evaluator, the Guo et al. metrics, physical plausibility,
AITS timing and the `mlct bench quality` tables. Nothing here is imported by training or the apps."""
