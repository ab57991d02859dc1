"""Offline graph optimisation of the exported models for onnxruntime-web (cold start).

`optimize_for_web(model)` runs onnxruntime's own *basic* graph optimisations (constant folding of
the torch.onnx shape arithmetic, redundant-node and common-subexpression elimination) once, at
export, and stores the result, so that the browser does not redo them while it builds a session.
It uses ORT_ENABLE_BASIC only: the result holds standard ONNX ops at the model's own opset (no
com.microsoft fused ops, nothing specific to the CPU execution provider), so the same file still
runs on the WebGPU backend, in Python and on older onnxruntime versions, and the browser still
applies its own extended fusions on top at load (`graphOptimizationLevel: 'all'`).

Symbolic dimensions are kept (batch, tokens, frames): nothing is pinned.

Weight-only int8 (quantize.quantize_weights_int8: int8 initializer -> Cast -> Mul -> Reshape)
is protected: saving an onnxruntime-optimised graph would fold those chains into fp32 weights and
double the text encoder's download (24 MB -> 55 MB). The chains are detached before the
optimisation (their outputs become placeholder graph inputs) and put back unchanged after it, so
the int8 weights ship as they are and are still folded to fp32 by the browser at load.

Why, measured (headless Chromium 156, onnxruntime-web 1.31.1 wasm, 1 thread, worker, on a
2-core CPU with two training jobs running; fresh page per trial, configurations interleaved,
sessions built in the worker's order text -> cluster -> denoiser -> decoder after ORT's warm-up):
  - serial session creation, median of 8 fresh pages: 2323 ms unoptimised -> 1981 ms with this
    function (-15 %; text encoder 1421 -> 1270, denoiser 482 -> 419, decoder 413 -> 302). An earlier,
    less loaded run of 8 pages: 1709 -> 1511 ms (-12 %). level="extended" (com.microsoft fused ops
    in the file, CPU-EP specific, hence not the default) gave 1750 / 1458 ms in the same two runs;
  - steady-state latency per call does not change (text 17.4 vs 17.7 ms, denoiser 3.38 vs 3.29,
    decoder 6.41 vs 6.90 ms, medians of 40 interleaved calls; noise) and the outputs are bit-identical;
    the browser/Python gap is in the kernels (fp32 GEMM ~6-7x, Erf/Gelu ~11x slower in WASM SIMD
    than native AVX-512 onnxruntime), not in the ~400 shape ops (a kernel call costs ~1.3 us).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

_INT8 = (TensorProto.INT8, TensorProto.UINT8)


def weight_chains(model: onnx.ModelProto) -> list[tuple[list[onnx.NodeProto], str, list[int]]]:
    """The Cast -> Mul -> Reshape chains that dequantize an int8 initializer whose every input is an
    initializer: (nodes, output name, output shape)."""
    g = model.graph
    inits = {i.name: i for i in g.initializer}
    producer_of = {o: n for n in g.node for o in n.output}
    consumers: dict[str, list[onnx.NodeProto]] = {}
    for n in g.node:
        for x in n.input:
            consumers.setdefault(x, []).append(n)
    chains = []
    for cast in g.node:
        if cast.op_type != "Cast" or len(cast.input) != 1:
            continue
        src = inits.get(cast.input[0])
        if src is None or src.data_type not in _INT8:
            continue
        nxt = consumers.get(cast.output[0], [])
        if len(nxt) != 1 or nxt[0].op_type != "Mul":
            continue
        mul = nxt[0]
        scale = [x for x in mul.input if x != cast.output[0]]
        if len(scale) != 1 or scale[0] not in inits or scale[0] in producer_of:
            continue
        nodes, out = [cast, mul], mul.output[0]
        shape = np.broadcast_shapes(tuple(src.dims), tuple(inits[scale[0]].dims))
        after = consumers.get(out, [])
        if (
            len(after) == 1
            and after[0].op_type == "Reshape"
            and after[0].input[0] == out
            and after[0].input[1] in inits
        ):
            reshape = after[0]
            target = numpy_helper.to_array(inits[reshape.input[1]]).astype(np.int64)
            if (target > 0).all():
                nodes.append(reshape)
                out, shape = reshape.output[0], tuple(int(d) for d in target)
        chains.append((nodes, out, [int(d) for d in shape]))
    return chains


def ort_optimised(
    model: onnx.ModelProto, level: str = "basic", fixed_dimensions: dict[str, int] | None = None
) -> onnx.ModelProto:
    """`model` as onnxruntime's CPU provider optimises it at `level`, saved back as ONNX;
    fixed_dimensions pins symbolic input dimensions first (as a session's free-dimension overrides)."""
    import onnxruntime as ort

    with tempfile.TemporaryDirectory(prefix="mlct-webopt-") as work:
        src, dst = Path(work) / "in.onnx", Path(work) / "out.onnx"
        onnx.save(model, str(src))
        opts = ort.SessionOptions()
        opts.graph_optimization_level = {
            "basic": ort.GraphOptimizationLevel.ORT_ENABLE_BASIC,
            "extended": ort.GraphOptimizationLevel.ORT_ENABLE_EXTENDED,
        }[level]
        opts.optimized_model_filepath = str(dst)
        for name, size in (fixed_dimensions or {}).items():
            opts.add_free_dimension_override_by_name(name, size)
        opts.intra_op_num_threads = 1
        opts.log_severity_level = 3
        ort.InferenceSession(str(src), opts, providers=["CPUExecutionProvider"])
        return onnx.load(str(dst))


def optimize_for_web(model: onnx.ModelProto, level: str = "basic") -> onnx.ModelProto:
    """ModelProto -> ModelProto: onnxruntime's basic (EP-independent) optimisations applied offline,
    int8 weight-dequantization chains kept as they are, graph input/output names, symbolic dims and
    opset unchanged. Idempotent: a second call returns an equivalent graph of the same size."""
    model = onnx.ModelProto.FromString(model.SerializeToString())  # never touch the caller's proto
    g = model.graph
    real_inputs = [i.name for i in g.input]
    outputs = [o.name for o in g.output]
    chains = weight_chains(model)
    detached = {id(n) for nodes, _, _ in chains for n in nodes}
    kept_nodes = [n for n in g.node if id(n) not in detached]
    chain_nodes = [n for n in g.node if id(n) in detached]  # original order (topological)
    chain_init_names = {x for n in chain_nodes for x in n.input}
    inits = list(g.initializer)
    chain_inits = [i for i in inits if i.name in chain_init_names]
    other_uses = {x for n in kept_nodes for x in n.input}
    if any(i.name in other_uses for i in chain_inits):
        raise ValueError("an int8 weight initializer is also used outside its dequantization chain")
    del g.node[:]
    g.node.extend(kept_nodes)
    del g.initializer[:]
    g.initializer.extend(i for i in inits if i.name not in chain_init_names)
    for _, out, shape in chains:
        g.input.append(helper.make_tensor_value_info(out, TensorProto.FLOAT, shape))

    opset = list(model.opset_import)
    opt = ort_optimised(model, level)

    og = opt.graph
    placeholders = {out for _, out, _ in chains}
    keep_inputs = [i for i in og.input if i.name not in placeholders]
    del og.input[:]
    og.input.extend(keep_inputs)
    body = list(og.node)
    del og.node[:]
    og.node.extend(chain_nodes + body)
    og.initializer.extend(chain_inits)
    # onnxruntime writes graph-internal value_info; keep it only for values that still exist
    names = {x for n in og.node for x in list(n.input) + list(n.output)} | {i.name for i in og.initializer}
    vi = [v for v in og.value_info if v.name in names]
    del og.value_info[:]
    og.value_info.extend(vi)
    # onnxruntime lists every domain it knows; keep the model's own and those the graph now uses
    used = {n.domain for n in og.node}
    extra = [o for o in opt.opset_import if o.domain in used and o.domain not in {x.domain for x in opset}]
    del opt.opset_import[:]
    opt.opset_import.extend(opset + extra)
    if [i.name for i in og.input] != real_inputs or [o.name for o in og.output] != outputs:
        raise RuntimeError("onnxruntime changed the graph's inputs or outputs")
    onnx.checker.check_model(opt)
    return opt


def optimize_file(src: Path | str, dst: Path | str, level: str = "basic") -> Path:
    """path -> path wrapper of optimize_for_web (dst may equal src)."""
    out = optimize_for_web(onnx.load(str(src)), level)
    onnx.save(out, str(dst))
    return Path(dst)
