"""MLCT: latent consistency training for text-to-motion."""
