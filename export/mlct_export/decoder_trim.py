"""The decoder graph computes only the frame queries a request needs, not all of them.

The autoencoder's decoder (mlct.models.autoencoder.MotionDecoder) runs its transformer over the
latent tokens and one query per `downsample` frames of the longest motion (4 + 49 tokens for
196 frames), and masks the queries past the asked length out of attention as keys. A masked query
therefore never changes a valid one, and only the two stride-2 transposed convolutions after the
transformer read past the last valid query: frame t reads queries up to floor((t + 3) / 4), at
most one past ceil(length / 4). So `trim_decoder_queries` slices the queries (and the mask's
query positions) to ceil(max(length) / ds) + EXTRA_QUERIES, capped at all of them, inside the
graph, from its `length` input.

Measured on the shipped decoder (2026-12-20): the joints are bit-identical at every length from
1 to 196 frames and for a batch of two lengths (onnxruntime Python; onnxruntime-web WASM at 80 and
196 frames); a 4 s motion (80 frames) decodes in 5.8 instead of 11.1 ms in onnxruntime-web
(WASM, 1 thread, Node) and 1.7 instead of 2.8 ms in onnxruntime Python; 196 frames cost the same.

It is done on the traced graph because the trace bakes the query count into it (torch.onnx traces
`queries[:q]` for the frames it was traced with, and its shape arithmetic folds to constants such
as the transformer's sequence length 53, which this replaces too). The margin is a graph
initializer (EXTRA_NAME), so a test can widen it to every query and compare.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

EXTRA_QUERIES = 2  # queries kept past ceil(length / ds): what the transposed convolutions read
PREFIX = "decoder_trim/"
EXTRA_NAME = (
    PREFIX + "extra_frames"
)  # ds - 1 + EXTRA_QUERIES * ds: added to the longest length before dividing by ds


def _int64(name: str, values: list[int]) -> onnx.TensorProto:
    return numpy_helper.from_array(np.asarray(values, dtype=np.int64), name)


def _find_one(found: list, what: str) -> object:
    if len(found) != 1:
        raise ValueError(
            f"decoder graph: expected one {what}, found {len(found)}; is it MotionDecoder's trace?"
        )
    return found[0]


def is_trimmed(model: onnx.ModelProto) -> bool:
    return any(i.name == EXTRA_NAME for i in model.graph.initializer)


def _constant_of(g: onnx.GraphProto, op: str, inits: dict, keep, what: str) -> str:
    """The one initializer that feeds input 0 of an `op` node and passes `keep`."""
    found = [
        n.input[0] for n in g.node if n.op_type == op and n.input[0] in inits and keep(inits[n.input[0]])
    ]
    return str(_find_one(found, what))


def _locate(model: onnx.ModelProto) -> dict:
    """The trace's constants that fix the query count: the mask's query positions arange(Q) * ds
    (Less of an int64 [1, Q]), the query table (Expand of a float [Q, width]) and the sequence
    length latent tokens + Q (an int64 constant the shape arithmetic folded to)."""
    g = model.graph
    inits = {i.name: i for i in g.initializer}
    latent = next((i for i in g.input if i.name == "latent"), None)
    if latent is None or not any(i.name == "length" for i in g.input):
        raise ValueError("decoder graph: expected inputs 'latent' and 'length'")
    latent_tokens = latent.type.tensor_type.shape.dim[1].dim_value
    steps_name = _constant_of(
        g,
        "Less",
        inits,
        lambda t: t.data_type == TensorProto.INT64 and len(t.dims) == 2,
        "mask of query positions (Less of an int64 [1, Q] constant)",
    )
    steps = numpy_helper.to_array(inits[steps_name]).reshape(-1)
    queries_total = len(steps)
    ds = int(steps[1] - steps[0]) if queries_total > 1 else 1
    if not np.array_equal(steps, np.arange(queries_total) * ds):
        raise ValueError(f"decoder graph: {steps_name} is not arange(Q) * downsample")
    queries_name = _constant_of(
        g,
        "Expand",
        inits,
        lambda t: t.data_type == TensorProto.FLOAT and t.dims[:1] == [queries_total],
        f"query table (Expand of a float [{queries_total}, width] constant)",
    )
    sequence = [queries_total + latent_tokens]
    seq_name = str(
        _find_one(
            [
                i.name
                for i in g.initializer
                if i.data_type == TensorProto.INT64
                and numpy_helper.to_array(i).reshape(-1).tolist() == sequence
            ],
            f"sequence length constant {sequence}",
        )
    )
    return {
        "steps": steps_name,
        "queries": queries_name,
        "sequence": seq_name,
        "ds": ds,
        "queries_total": queries_total,
        "latent_tokens": latent_tokens,
    }


def trim_decoder_queries(model: onnx.ModelProto, extra_queries: int = EXTRA_QUERIES) -> onnx.ModelProto:
    """ModelProto -> ModelProto (a copy): the decoder with its queries sliced to what `length`
    needs. Inputs, outputs and their values unchanged; a graph already trimmed is returned as is."""
    model = onnx.ModelProto.FromString(model.SerializeToString())
    if is_trimmed(model):
        return model
    found = _locate(model)
    g, p, ds = model.graph, PREFIX, found["ds"]
    g.initializer.extend(
        [
            _int64(EXTRA_NAME, [extra_queries * ds + ds - 1]),
            _int64(p + "downsample", [ds]),
            _int64(p + "all_queries", [found["queries_total"]]),
            _int64(p + "zero", [0]),
            _int64(p + "axis1", [1]),
            _int64(p + "latent_tokens", [found["latent_tokens"]]),
        ]
    )
    head = [
        helper.make_node("ReduceMax", ["length"], [p + "longest"], keepdims=1),
        helper.make_node("Add", [p + "longest", EXTRA_NAME], [p + "padded"]),
        helper.make_node("Div", [p + "padded", p + "downsample"], [p + "needed"]),
        helper.make_node("Min", [p + "needed", p + "all_queries"], [p + "kept"]),
        helper.make_node("Slice", [found["queries"], p + "zero", p + "kept", p + "zero"], [p + "queries"]),
        helper.make_node("Slice", [found["steps"], p + "zero", p + "kept", p + "axis1"], [p + "steps"]),
        helper.make_node("Add", [p + "kept", p + "latent_tokens"], [p + "sequence"]),
    ]
    renamed = {found[k]: p + k for k in ("queries", "steps", "sequence")}
    for n in g.node:
        for k, x in enumerate(n.input):
            if x in renamed:
                n.input[k] = renamed[x]
    body = list(g.node)
    del g.node[:]
    g.node.extend(head + body)
    used = {x for n in g.node for x in n.input}
    kept = [i for i in g.initializer if i.name in used]
    del g.initializer[:]
    g.initializer.extend(kept)
    onnx.checker.check_model(model)
    return model


def trim_decoder_file(src: Path | str, dst: Path | str) -> Path:
    """path -> path wrapper of trim_decoder_queries (dst may equal src)."""
    onnx.save(trim_decoder_queries(onnx.load(str(src))), str(dst))
    return Path(dst)
