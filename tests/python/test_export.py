"""The shipped models in public/models: graphs, manifest, hashes, and agreement with PyTorch."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import onnx
import pytest

from mlct.inference.onnx_pipeline import ModelFileError, OnnxPipeline
from mlct.models import sampler as S

ROOT = Path(__file__).resolve().parents[2]
MODELS = ROOT / "public" / "models"
VECTORS = ROOT / "tests" / "vectors"
MANIFEST = json.loads((MODELS / "manifest.json").read_text())


@pytest.mark.parametrize("key", ["text_encoder", "cluster", "denoiser", "decoder"])
def test_shipped_graphs_pass_the_checker_and_match_the_contract(key):
    entry = MANIFEST["models"][key]
    model = onnx.load(str(MODELS / entry["file"]))
    onnx.checker.check_model(model)
    assert any(o.domain in ("", "ai.onnx") and o.version == 17 for o in model.opset_import)
    init = {i.name for i in model.graph.initializer}
    names = [i.name for i in model.graph.input if i.name not in init]
    assert names == [i["name"] for i in entry["inputs"]]
    assert [o.name for o in model.graph.output] == [o["name"] for o in entry["outputs"]]


def test_manifest_hashes_and_sizes_match_the_files():
    import hashlib

    total = 0
    for entry in MANIFEST["models"].values():
        data = (MODELS / entry["file"]).read_bytes()
        assert len(data) == entry["bytes"]
        assert hashlib.sha256(data).hexdigest() == entry["sha256"]
        total += len(data)
    assert total < 40e6  # the shipped budget


def test_manifest_constants_are_the_samplers():
    sched = S.Schedule()
    m = MANIFEST["sampler"]
    np.testing.assert_allclose(m["grid"], sched.grid, rtol=1e-15)
    assert {k: m[k] for k in ("beta0", "beta1", "eps", "T", "N", "rho", "eta", "time_scale")} == {
        k: getattr(sched, k) for k in ("beta0", "beta1", "eps", "T", "N", "rho", "eta", "time_scale")}
    assert MANIFEST["motion"]["joint_names"][0] == "pelvis" and len(MANIFEST["motion"]["parents"]) == 22
    assert "CC BY-NC 4.0" in MANIFEST["licence"]["models"]


@pytest.mark.parametrize("damage", ["truncate", "flip", "delete"])
def test_a_damaged_model_file_is_named(tmp_path, damage):
    copy = tmp_path / "models"
    shutil.copytree(MODELS, copy)
    target = copy / MANIFEST["models"]["decoder"]["file"]
    data = target.read_bytes()
    if damage == "truncate":
        target.write_bytes(data[: len(data) // 2])
    elif damage == "flip":
        target.write_bytes(data[:100] + bytes([data[100] ^ 0xFF]) + data[101:])
    else:
        target.unlink()
    with pytest.raises(ModelFileError, match=MANIFEST["models"]["decoder"]["file"].replace(".", r"\.")):
        OnnxPipeline(copy)


def test_onnxruntime_pipeline_reproduces_pytorch_on_the_vectors():
    """tests/vectors/sampler_trace.json carries the PyTorch sampler's joints for the same prompt and
    noise; the shipped (partly int8) ONNX pipeline must land close to them."""
    trace = json.loads((VECTORS / "sampler_trace.json").read_text())
    cases = [c for c in trace["cases"] if "torch_joints" in c]
    if not cases:
        pytest.skip("vectors were written without a PyTorch checkpoint (mlct export --run ...)")
    pipe = OnnxPipeline(MODELS)
    fps = MANIFEST["motion"]["fps"]
    errors = []
    for case in cases:
        res = pipe.generate(case["prompt"], case["nfe"], case["omega"], case["frames"] / fps, case["seed"])
        torch_joints = np.array(case["torch_joints"]).reshape(-1, 22, 3)
        errors.append(1000 * np.linalg.norm(res.joints - torch_joints, axis=-1).mean())
        np.testing.assert_allclose(res.latent.ravel(), case["latent"], atol=1e-4)
    # the export's own precision rule (export_onnx: int8 where the mean joint error over its
    # prompts stays <= 10 mm); single motions vary more (bench/export.md: worst prompt 27 mm)
    assert np.mean(errors) <= 10 and max(errors) < 30, errors


def test_text_encoder_int8_is_weight_only_and_close_to_fp32(tmp_path):
    """quantize_int8 on a graph fed `input_ids` stores int8 weights (embedding table per row,
    MatMul weights blockwise) and keeps fp32 activations, using only standard ONNX ops."""
    import onnxruntime as ort
    from onnx import TensorProto, helper, numpy_helper

    from mlct_export.quantize import quantize_int8

    rng = np.random.default_rng(0)
    table = rng.standard_normal((500, 64)).astype(np.float32)
    w = (rng.standard_normal((64, 96)) * np.linspace(0.1, 3, 64)[:, None]).astype(np.float32)
    graph = helper.make_graph(
        [helper.make_node("Gather", ["table", "input_ids"], ["h"], axis=0),
         helper.make_node("MatMul", ["h", "w"], ["embedding"])], "tiny",
        [helper.make_tensor_value_info("input_ids", TensorProto.INT64, ["b", "t"])],
        [helper.make_tensor_value_info("embedding", TensorProto.FLOAT, ["b", "t", 96])],
        [numpy_helper.from_array(table, "table"), numpy_helper.from_array(w, "w")])
    src, dst = tmp_path / "text.fp32.onnx", tmp_path / "text.int8.onnx"
    onnx.save(helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)]), str(src))
    quantize_int8(src, dst)
    model = onnx.load(str(dst))
    assert {n.op_type for n in model.graph.node} <= {"Gather", "Cast", "Mul", "Reshape", "MatMul"}
    assert all(o.domain in ("", "ai.onnx") for o in model.opset_import)
    assert dst.stat().st_size < 0.3 * src.stat().st_size
    ids = rng.integers(0, 500, (2, 7))
    ref = table[ids] @ w
    out = ort.InferenceSession(str(dst), providers=["CPUExecutionProvider"]).run(None, {"input_ids": ids})[0]
    cos = (out * ref).sum(-1) / np.linalg.norm(out, axis=-1) / np.linalg.norm(ref, axis=-1)
    assert cos.min() > 0.999


def test_denoiser_int8_is_weight_only_too(tmp_path):
    """Every graph's int8 candidate is weight-only: a MatMul graph not fed `input_ids` (the
    denoiser, the decoder) gets no dynamic activation quantization, so its output stays within
    the weights' blockwise rounding of fp32."""
    import onnxruntime as ort
    from onnx import TensorProto, helper, numpy_helper

    from mlct_export.quantize import quantize_int8

    rng = np.random.default_rng(1)
    w1 = rng.standard_normal((64, 128)).astype(np.float32) / 8
    w2 = rng.standard_normal((128, 64)).astype(np.float32) / 11
    graph = helper.make_graph(
        [helper.make_node("MatMul", ["sample", "w1"], ["h"]),
         helper.make_node("Tanh", ["h"], ["a"]),
         helper.make_node("MatMul", ["a", "w2"], ["denoised"])], "tiny",
        [helper.make_tensor_value_info("sample", TensorProto.FLOAT, ["b", 16, 64])],
        [helper.make_tensor_value_info("denoised", TensorProto.FLOAT, ["b", 16, 64])],
        [numpy_helper.from_array(w1, "w1"), numpy_helper.from_array(w2, "w2")])
    src, dst = tmp_path / "denoiser.fp32.onnx", tmp_path / "denoiser.int8.onnx"
    onnx.save(helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)]), str(src))
    quantize_int8(src, dst)
    ops = {n.op_type for n in onnx.load(str(dst)).graph.node}
    assert ops <= {"Cast", "Mul", "Reshape", "MatMul", "Tanh"}, ops
    assert dst.stat().st_size < 0.35 * src.stat().st_size
    x = rng.standard_normal((3, 16, 64)).astype(np.float32)
    ref = np.tanh(x @ w1) @ w2
    out = ort.InferenceSession(str(dst), providers=["CPUExecutionProvider"]).run(None, {"sample": x})[0]
    assert np.abs(out - ref).max() < 0.02 * np.abs(ref).max()
    assert np.abs(out - ref).max() > 0  # the weights really were rounded
