"""MLCT: latent consistency training for text-to-motion."""

# The stage-2 run that public/models is exported from: the default of every command that loads a
# trained model (generate, gallery, export, test vectors) and the main rows of bench/quality.
SHIPPED_RUN = "ct_cpu_v7_ae6"
SHIPPED_RUN_DIR = f"runs/{SHIPPED_RUN}"
