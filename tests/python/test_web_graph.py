"""export/mlct_export/web_graph.py: the browser's prebuilt form of a shipped graph.

The external weights rebuilt from the model file by the recipe (the sha256 Python wrote), a session
of the web form against the model file built with "all" and the same pinned dimensions:
bit-identical; a toy int8 graph through quantize_weights_int8 end to end; re-running the exporter on
the shipped folder gives a web form that behaves the same."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
import pytest
from onnx import TensorProto, helper, numpy_helper

from mlct_export.quantize import quantize_weights_int8
from mlct_export.web_graph import (
    WEB_GRAPH_KEYS,
    external_weights,
    refresh_web_graphs,
    web_graph,
    web_session,
)

ROOT = Path(__file__).resolve().parents[2]
MODELS = ROOT / "public" / "models"
MANIFEST_PATH = MODELS / "manifest.json"
shipped = pytest.mark.skipif(not MANIFEST_PATH.exists(), reason="no exported models in public/models")


def _manifest() -> dict:
    return json.loads(MANIFEST_PATH.read_text())


def _all_session(path: Path, fixed: dict[str, int]) -> ort.InferenceSession:
    so = ort.SessionOptions()
    so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    for name, size in fixed.items():
        so.add_free_dimension_override_by_name(name, size)
    return ort.InferenceSession(str(path), so, providers=["CPUExecutionProvider"])


def _denoiser_feeds(seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {
        "sample": rng.standard_normal((1, 4, 128), np.float32),
        "timestep": np.array([rng.uniform(0, 1000)], np.float32),
        "embedding": rng.standard_normal((1, 384), np.float32),
        "omega": np.array([rng.uniform(0, 5)], np.float32),
        "reference": rng.standard_normal((1, 4, 128), np.float32),
    }


def _assert_same_denoiser(models_dir: Path, entry: dict) -> None:
    web = web_session(models_dir, entry["web_graph"], entry["file"])
    int8 = _all_session(models_dir / entry["file"], entry["web_graph"]["fixed_dimensions"])
    for seed in range(3):
        feeds = _denoiser_feeds(seed)
        np.testing.assert_array_equal(web.run(None, feeds)[0], int8.run(None, feeds)[0])


@shipped
def test_the_shipped_models_that_get_one_have_one():
    models = _manifest()["models"]
    assert sorted(k for k, m in models.items() if "web_graph" in m) == sorted(WEB_GRAPH_KEYS)
    for key in WEB_GRAPH_KEYS:
        graph = models[key]["web_graph"]
        path = MODELS / graph["file"]
        assert path.stat().st_size == graph["bytes"] < 200_000
        assert hashlib.sha256(path.read_bytes()).hexdigest() == graph["sha256"]
    assert models["denoiser"]["web_graph"]["fixed_dimensions"] == {"batch": 1}


@shipped
def test_the_recipe_rebuilds_the_buffer_python_hashed():
    for entry in _manifest()["models"].values():
        if "web_graph" in entry:
            weights = external_weights((MODELS / entry["file"]).read_bytes(), entry["web_graph"])
            assert len(weights) == entry["web_graph"]["weights_bytes"]
            assert hashlib.sha256(weights).hexdigest() == entry["web_graph"]["weights_sha256"]


@shipped
def test_the_shipped_denoiser_web_graph_is_bit_identical_to_its_int8_file():
    _assert_same_denoiser(MODELS, _manifest()["models"]["denoiser"])


@shipped
def test_the_shipped_text_encoder_web_graph_is_bit_identical_to_its_int8_file():
    entry = _manifest()["models"]["text_encoder"]
    assert entry["web_graph"]["fixed_dimensions"] == {}  # a timeline encodes its prompts in batches
    web = web_session(MODELS, entry["web_graph"], entry["file"])
    int8 = _all_session(MODELS / entry["file"], {})
    ids = np.array([[101, 1037, 2711, 10457, 1996, 2157, 2192, 102], [101, 1037, 2711, 7365, 102, 0, 0, 0]])
    feeds = {"input_ids": ids, "attention_mask": (ids > 0).astype(np.int64)}
    np.testing.assert_array_equal(web.run(None, feeds)[0], int8.run(None, feeds)[0])


@shipped
def test_the_shipped_decoder_web_graph_is_bit_identical_to_its_fp32_file_built_with_all():
    entry = _manifest()["models"]["decoder"]
    web = web_session(MODELS, entry["web_graph"], entry["file"])
    fp32 = _all_session(MODELS / entry["file"], {"batch": 1})
    latent = np.random.default_rng(0).standard_normal((1, 4, 128), np.float32)
    for frames in (40, 196):
        feeds = {"latent": latent, "length": np.array([frames], np.int64)}
        np.testing.assert_array_equal(web.run(None, feeds)[0], fp32.run(None, feeds)[0])


@shipped
def test_refreshing_a_copy_of_the_shipped_folder_gives_an_equivalent_web_graph(tmp_path):
    models = _manifest()["models"]
    for name in ["manifest.json", *(models[key]["file"] for key in WEB_GRAPH_KEYS)]:
        shutil.copyfile(MODELS / name, tmp_path / name)
    (tmp_path / "stale.web.onnx").write_bytes(b"old")
    refresh_web_graphs(tmp_path)
    refreshed = json.loads((tmp_path / "manifest.json").read_text())["models"]
    assert not (tmp_path / "stale.web.onnx").exists()
    for key in WEB_GRAPH_KEYS:
        assert len(refreshed[key]["web_graph"]["tensors"]) == len(models[key]["web_graph"]["tensors"])
    _assert_same_denoiser(tmp_path, refreshed["denoiser"])


def _toy_int8(tmp_path: Path) -> Path:
    """x (batch, 64) @ W1 (64, 96) -> Relu -> @ W2 (96, 8) + b: both weights int8, the bias fp32."""
    rng = np.random.default_rng(7)
    w1, w2 = rng.standard_normal((64, 96), np.float32), rng.standard_normal((96, 8), np.float32)
    b = rng.standard_normal(8).astype(np.float32) * 10
    graph = helper.make_graph(
        [
            helper.make_node("MatMul", ["x", "w1"], ["h"]),
            helper.make_node("Relu", ["h"], ["r"]),
            helper.make_node("MatMul", ["r", "w2"], ["m"]),
            helper.make_node("Add", ["m", "b"], ["y"]),
        ],
        "toy",
        [helper.make_tensor_value_info("x", TensorProto.FLOAT, ["batch", 64])],
        [helper.make_tensor_value_info("y", TensorProto.FLOAT, ["batch", 8])],
        [numpy_helper.from_array(a, n) for a, n in ((w1, "w1"), (w2, "w2"), (b, "b"))],
    )
    opset = [helper.make_opsetid("", 17)]
    model = quantize_weights_int8(helper.make_model(graph, opset_imports=opset))
    path = tmp_path / "toy.int8.onnx"
    onnx.save(model, path)
    return path


def test_a_toy_int8_graph_round_trips(tmp_path):
    path = _toy_int8(tmp_path)
    entry = web_graph(path, tmp_path, {"batch": 1})
    assert entry["file"] == "toy.web.onnx" and entry["weights"] == "toy.web.weights"
    kinds = sorted("copy" if "copy" in t else "dequantize" for t in entry["tensors"])
    assert kinds == ["dequantize", "dequantize"]  # the 32-byte bias stays in the graph file
    assert all(t["offset"] % 16 == 0 for t in entry["tensors"])
    graph = onnx.load(tmp_path / entry["file"], load_external_data=False)
    external = [i for i in graph.graph.initializer if i.data_location == TensorProto.EXTERNAL]
    assert len(external) == 2 and all(not i.raw_data for i in external)
    web = web_session(tmp_path, entry, path.name)
    int8 = _all_session(path, {"batch": 1})
    x = np.random.default_rng(0).standard_normal((1, 64), np.float32)
    np.testing.assert_array_equal(web.run(None, {"x": x})[0], int8.run(None, {"x": x})[0])
