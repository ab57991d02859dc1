"""export/mlct_export/decoder_trim.py: the shipped decoder computes only the queries a length needs.

Its margin is a graph initializer: widened to every query, the graph computes what the untrimmed
decoder did, and the joints must not change by a bit at any length or in a batch of lengths."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
import pytest
from onnx import numpy_helper

from mlct_export.decoder_trim import EXTRA_NAME, is_trimmed, trim_decoder_queries

ROOT = Path(__file__).resolve().parents[2]
MODELS = ROOT / "public" / "models"
MANIFEST_PATH = MODELS / "manifest.json"
pytestmark = pytest.mark.skipif(not MANIFEST_PATH.exists(), reason="no exported models in public/models")
MANIFEST = json.loads(MANIFEST_PATH.read_text()) if MANIFEST_PATH.exists() else {"models": {}}


def _model(key: str) -> onnx.ModelProto:
    return onnx.load(str(MODELS / MANIFEST["models"][key]["file"]))


def _session(model: onnx.ModelProto) -> ort.InferenceSession:
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    opts.log_severity_level = 3
    return ort.InferenceSession(model.SerializeToString(), opts, providers=["CPUExecutionProvider"])


def _untrimmed(model: onnx.ModelProto) -> onnx.ModelProto:
    """The same graph with the margin so wide that every query is kept (the trace's computation)."""
    wide = onnx.ModelProto.FromString(model.SerializeToString())
    for k, init in enumerate(wide.graph.initializer):
        if init.name == EXTRA_NAME:
            wide.graph.initializer[k].CopyFrom(
                numpy_helper.from_array(np.array([10**6], np.int64), EXTRA_NAME)
            )
    return wide


def test_the_shipped_decoder_is_trimmed():
    assert is_trimmed(_model("decoder"))


def test_trimming_changes_no_joint_at_any_length_or_batch():
    shipped = _model("decoder")
    trimmed, full = _session(shipped), _session(_untrimmed(shipped))
    rng = np.random.default_rng(0)
    tokens, dim = MANIFEST["latent"]["tokens"], MANIFEST["latent"]["dim"]
    for length in (1, 2, 3, 4, 5, 39, 40, 41, 79, 80, 81, 150, 191, 192, 193, 195, 196):
        feeds = {
            "latent": rng.uniform(-1, 1, (1, tokens, dim)).astype(np.float32),
            "length": np.array([length]),
        }
        a, b = trimmed.run(None, feeds)[0], full.run(None, feeds)[0]
        assert a.shape == b.shape == (1, length, 22, 3)
        np.testing.assert_array_equal(a, b, err_msg=f"length {length}")
    lengths = np.array([30, 196, 81])
    feeds = {"latent": rng.uniform(-1, 1, (3, tokens, dim)).astype(np.float32), "length": lengths}
    a, b = trimmed.run(None, feeds)[0], full.run(None, feeds)[0]
    for i, length in enumerate(lengths):  # frames past a row's own length are not meaningful
        np.testing.assert_array_equal(a[i, :length], b[i, :length], err_msg=f"batch row {i}")


def test_trimming_is_idempotent_and_refuses_other_graphs():
    shipped = _model("decoder")
    assert trim_decoder_queries(shipped).SerializeToString() == shipped.SerializeToString()
    with pytest.raises(ValueError, match="expected inputs 'latent' and 'length'"):
        trim_decoder_queries(_model("cluster"))
