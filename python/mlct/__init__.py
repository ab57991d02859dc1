"""MLCT: latent consistency training for text-to-motion."""

from pathlib import Path

# The stage-2 run that public/models is exported from: the default of every command that loads a
# trained PyTorch model (gallery, export, test vectors) and the main rows of bench/quality.
SHIPPED_RUN = "ct_cpu_v7_ae6"
SHIPPED_RUN_DIR = f"runs/{SHIPPED_RUN}"
# The shipped ONNX export, found from the package so that it resolves from any working directory.
SHIPPED_MODELS_DIR = Path(__file__).resolve().parents[2] / "public" / "models"
