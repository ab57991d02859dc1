"""The two training stages (autoencoder, consistency model), their shared loop and `mlct rebuild`.
Nothing outside train/ imports from here."""
