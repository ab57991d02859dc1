"""Text -> joints with a trained model: the seeded noise, the PyTorch runner of a training run and the
ONNX runner the app, the CLI and the export's parity checks use. Imports data/ and models/ only."""
