"""ONNX export of the trained models, the manifest, and the shared test vectors."""
