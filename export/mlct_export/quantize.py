"""Step 2 of `mlct export`: the int8 candidate of each fp32 graph, weight-only and blockwise."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import onnx

from mlct_export.web_optimize import optimize_file

INT8_KEYS = ("text_encoder", "denoiser", "decoder")  # the cluster graph has no int8 candidate: fp32 always


WEIGHT_BLOCK = 32  # int8 scale granularity along a MatMul weight's input axis


def _int8_blocks(w: np.ndarray, block: int) -> tuple[np.ndarray, np.ndarray]:
    """Symmetric int8 of a (K, N) matrix with one fp32 scale per `block` rows of each column:
    (K // block, block, N) int8 and (K // block, 1, N) scales; a K that `block` does not divide
    gets one scale per column."""
    k, n = w.shape
    b = block if k % block == 0 else k
    w3 = w.reshape(k // b, b, n)
    s = np.abs(w3).max(axis=1, keepdims=True) / 127.0
    s = np.where(s > 0, s, 1.0).astype(np.float32)
    return np.clip(np.round(w3 / s), -127, 127).astype(np.int8), s


def quantize_weights_int8(model: onnx.ModelProto, block: int = WEIGHT_BLOCK) -> onnx.ModelProto:
    """Weight-only int8: every 2-D MatMul weight becomes blockwise int8 + a constant
    Cast -> Mul -> Reshape that onnxruntime folds back to fp32 at session load, and every 2-D
    Gather table (the embeddings) becomes per-row int8 whose rows and scales are gathered and then
    scaled. Activations stay fp32, so there is no activation rounding: for the text encoder this
    is cosine 0.9995 min / 0.9998 mean to fp32 against 0.977 / 0.993 for dynamic quantization, at
    24.3 MB (measured on 52 prompts, onnxruntime CPU). Only standard opset-13 ops
    (Cast, Mul, Reshape, Gather), all in onnxruntime-web's wasm build."""
    from onnx import TensorProto, helper, numpy_helper

    g = model.graph
    inits = {i.name: i for i in g.initializer}
    uses: dict[str, int] = {}
    for node in g.node:
        for x in node.input:
            uses[x] = uses.get(x, 0) + 1
    head, body, new_inits, done, drop = [], [], [], {}, set()

    def fresh(name: str) -> str:
        return f"{name}__wq"

    for node in g.node:
        if node.op_type == "MatMul" and node.input[1] in inits and len(inits[node.input[1]].dims) == 2:
            name = node.input[1]
            if name not in done:
                w = numpy_helper.to_array(inits[name]).astype(np.float32)
                q, s = _int8_blocks(w, block)
                base = fresh(name)
                new_inits += [
                    numpy_helper.from_array(q, base + "_q"),
                    numpy_helper.from_array(s, base + "_s"),
                    numpy_helper.from_array(np.array(w.shape, np.int64), base + "_shape"),
                ]
                head += [
                    helper.make_node("Cast", [base + "_q"], [base + "_c"], to=TensorProto.FLOAT),
                    helper.make_node("Mul", [base + "_c", base + "_s"], [base + "_m"]),
                    helper.make_node("Reshape", [base + "_m", base + "_shape"], [base]),
                ]
                done[name] = base
            node.input[1] = done[name]
            uses[name] -= 1
            drop.add(name)
        elif (
            node.op_type == "Gather"
            and node.input[0] in inits
            and len(inits[node.input[0]].dims) == 2
            and all(a.i == 0 for a in node.attribute if a.name == "axis")
            and np.prod(inits[node.input[0]].dims) >= 4096
        ):
            name, out = node.input[0], node.output[0]
            base = fresh(name)
            if name not in done:
                w = numpy_helper.to_array(inits[name]).astype(np.float32)
                q, s = _int8_blocks(w.T, w.shape[1])  # one scale per row of the table
                new_inits += [
                    numpy_helper.from_array(np.ascontiguousarray(q[0].T), base + "_q"),
                    numpy_helper.from_array(np.ascontiguousarray(s[0].T), base + "_s"),
                ]
                done[name] = base
            node.input[0] = base + "_q"
            node.output[0] = fresh(out) + "_q"
            uses[name] -= 1
            drop.add(name)
            body += [
                node,
                helper.make_node("Gather", [base + "_s", node.input[1]], [fresh(out) + "_s"], axis=0),
                helper.make_node("Cast", [fresh(out) + "_q"], [fresh(out) + "_c"], to=TensorProto.FLOAT),
                helper.make_node("Mul", [fresh(out) + "_c", fresh(out) + "_s"], [out]),
            ]
            continue
        body.append(node)
    kept = [i for i in g.initializer if not (i.name in drop and uses.get(i.name, 0) == 0)]
    del g.initializer[:]
    g.initializer.extend(kept + new_inits)
    del g.node[:]
    g.node.extend(head + body)
    return model


def quantize_int8(src: Path, dst: Path) -> None:
    """The int8 candidate of one fp32 graph: weight-only blockwise int8 (`quantize_weights_int8`)
    for every graph. Dynamic quantization's activation rounding cost the text encoder 0.023 cosine
    at worst, which the motion model turns into ~16 mm of joint error; on `ct_cpu_v6`, int8 text
    encoder + per-channel dynamic int8 denoiser gave 13.2 mm of pipeline joint error, + weight-only
    int8 denoiser 8.6 mm (int8 text encoder alone: 7.3 mm). The price: onnxruntime folds the
    weights back to fp32 at load and computes in fp32, so int8 shrinks the download, not the
    latency."""
    model = onnx.load(str(src))
    onnx.save(quantize_weights_int8(model), str(dst))
    onnx.checker.check_model(onnx.load(str(dst)))


def int8_candidates(files32: dict[str, Path], work: Path) -> dict[str, Path]:
    """The int8 graphs beside the fp32 ones in `work`, optimised like them."""
    files8 = {k: work / f"{k}.int8.onnx" for k in INT8_KEYS}
    for k, p in files8.items():
        quantize_int8(files32[k], p)
        optimize_file(p, p)  # folds the int8 graph's own shape arithmetic; its weight chains stay int8
    return files8
