"""export/mlct_export/web_optimize.py: offline onnxruntime-basic optimisation of the shipped graphs.

Parity against the unoptimised model on real inputs (onnxruntime CPU, 1 thread), int8 weights kept,
input/output names and symbolic dimensions kept, idempotent."""

from __future__ import annotations

import functools
import json
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
import pytest

from mlct_export.web_optimize import optimize_for_web

ROOT = Path(__file__).resolve().parents[2]
MODELS = ROOT / "public" / "models"
MANIFEST_PATH = MODELS / "manifest.json"
pytestmark = pytest.mark.skipif(not MANIFEST_PATH.exists(), reason="no exported models in public/models")
MANIFEST = json.loads(MANIFEST_PATH.read_text()) if MANIFEST_PATH.exists() else {"models": {}}
KEYS = ["text_encoder", "cluster", "denoiser", "decoder"]
TOL = 1e-4


def _session(model: onnx.ModelProto) -> ort.InferenceSession:
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    opts.inter_op_num_threads = 1
    opts.log_severity_level = 3
    return ort.InferenceSession(model.SerializeToString(), opts, providers=["CPUExecutionProvider"])


@functools.cache
def _pipeline():
    from mlct.inference.onnx_pipeline import OnnxPipeline

    return OnnxPipeline(MODELS, threads=1)


def _feeds(key: str, batch: int = 1) -> list[dict[str, np.ndarray]]:
    """Real inputs: token ids of real prompts, the text encoder's and cluster model's real outputs."""
    pipe = _pipeline()
    prompts = ["a person waves the right hand in a tired way", "a person walks forward", ""]
    out = []
    rng = np.random.default_rng(0)
    n, d = pipe.latent_shape
    for k, prompt in enumerate(prompts):
        tok = pipe.tokenize(prompt)
        text = {"input_ids": tok.input_ids, "attention_mask": tok.attention_mask}
        emb = pipe._sessions["text_encoder"].run(None, text)[0]
        ref = pipe._sessions["cluster"].run(None, {"embedding": emb})[0]
        emb, ref = np.repeat(emb, batch, 0), np.repeat(ref, batch, 0)
        feeds = {
            "text_encoder": {a: np.repeat(v, batch, 0) for a, v in text.items()},
            "cluster": {"embedding": emb},
            "denoiser": {
                "sample": rng.standard_normal((batch, n, d)).astype(np.float32),
                "timestep": np.full((batch,), [0.002, 0.5, 80.0][k], np.float32),
                "embedding": emb,
                "omega": np.full((batch,), [0.0, 4.0, 8.0][k], np.float32),
                "reference": ref,
            },
            "decoder": {
                "latent": np.clip(rng.standard_normal((batch, n, d)) * 0.5, -1, 1).astype(np.float32),
                "length": np.full((batch,), [80, 20, 196][k], np.int64),
            },
        }
        out.append(feeds[key])
    return out


@pytest.fixture(scope="module")
def models() -> dict[str, tuple[onnx.ModelProto, onnx.ModelProto]]:
    got = {}
    for key in KEYS:
        original = onnx.load(str(MODELS / MANIFEST["models"][key]["file"]))
        got[key] = (original, optimize_for_web(original))
    return got


@pytest.mark.parametrize("key", KEYS)
@pytest.mark.parametrize("batch", [1, 3])
def test_outputs_match_the_unoptimised_model(models, key, batch):
    original, optimized = models[key]
    a, b = _session(original), _session(optimized)
    for feeds in _feeds(key, batch):
        for x, y in zip(a.run(None, feeds), b.run(None, feeds), strict=True):
            assert x.shape == y.shape
            assert float(np.abs(x - y).max()) <= TOL


@pytest.mark.parametrize("key", KEYS)
def test_interface_precision_and_size_are_kept(models, key):
    original, optimized = models[key]
    onnx.checker.check_model(optimized)

    def io(m):
        dims = lambda v: [d.dim_param or d.dim_value for d in v.type.tensor_type.shape.dim]  # noqa: E731
        values = list(m.graph.input) + list(m.graph.output)
        return [(v.name, v.type.tensor_type.elem_type, dims(v)) for v in values]

    assert io(optimized) == io(original)
    opsets = lambda m: [(o.domain, o.version) for o in m.opset_import]  # noqa: E731
    assert opsets(optimized) == opsets(original)
    assert all(n.domain in ("", "ai.onnx") for n in optimized.graph.node)  # standard ops only
    # never more nodes (the shipped files are optimised already, so a second pass may keep them all)
    assert len(optimized.graph.node) <= len(original.graph.node)
    # weight-only int8 stays int8: no fp32 re-bloat of the text encoder
    int8 = lambda m: sum(  # noqa: E731
        int(np.prod(i.dims)) for i in m.graph.initializer if i.data_type == onnx.TensorProto.INT8
    )
    assert int8(optimized) == int8(original)
    assert optimized.ByteSize() <= original.ByteSize() * 1.01


@pytest.mark.parametrize("key", KEYS)
def test_idempotent(models, key):
    _, once = models[key]
    twice = optimize_for_web(once)
    # onnxruntime may re-sort the nodes topologically; the set of ops must not change
    assert sorted(n.op_type for n in twice.graph.node) == sorted(n.op_type for n in once.graph.node)
    assert abs(twice.ByteSize() - once.ByteSize()) <= 0.001 * once.ByteSize()
    feeds = _feeds(key)[0]
    for x, y in zip(_session(once).run(None, feeds), _session(twice).run(None, feeds), strict=True):
        assert float(np.abs(x - y).max()) <= TOL


def test_the_caller_model_is_not_modified(models):
    original = onnx.load(str(MODELS / MANIFEST["models"]["text_encoder"]["file"]))
    before = original.SerializeToString()
    optimize_for_web(original)
    assert original.SerializeToString() == before


def test_constant_subgraphs_are_folded_away():
    # y = x * (a + b): the Add of two initializers is folded into one constant at export
    from onnx import TensorProto, helper, numpy_helper

    a = numpy_helper.from_array(np.full((3,), 2.0, np.float32), "a")
    b = numpy_helper.from_array(np.full((3,), 0.5, np.float32), "b")
    graph = helper.make_graph(
        [helper.make_node("Add", ["a", "b"], ["ab"]), helper.make_node("Mul", ["x", "ab"], ["y"])],
        "fold",
        [helper.make_tensor_value_info("x", TensorProto.FLOAT, ["batch", 3])],
        [helper.make_tensor_value_info("y", TensorProto.FLOAT, ["batch", 3])],
        [a, b],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    out = optimize_for_web(model)
    assert [n.op_type for n in out.graph.node] == ["Mul"]
    x = np.arange(6, dtype=np.float32).reshape(2, 3)
    sess = ort.InferenceSession(out.SerializeToString(), providers=["CPUExecutionProvider"])
    y = sess.run(None, {"x": x})[0]
    np.testing.assert_allclose(y, x * 2.5)
