"""The browser's form of a shipped graph: onnxruntime's load-time work done once, at export.

onnxruntime optimises a graph every time it builds a session: an int8 graph
(quantize.quantize_weights_int8) has its int8 + scale weight chains folded back to fp32 and then
fused ("all"), and an fp32 graph is built as exported ("disabled") or pays the same passes. For the
denoiser that was most of its 440-570 ms build on the demo's start-up path. `web_graph` runs the
optimisation once, here (onnxruntime ORT_ENABLE_EXTENDED, the input dimensions the browser pins
pinned too), and stores the result as `<key>.web.onnx`: the optimised graph with its large
initializers moved out as *external data*, so the file holds ops and small constants only (80-160 kB).

The external weights are never shipped: the browser computes them from the model file it already
downloads and verifies, by the recipe in the manifest (`web_graph.tensors`), each tensor either a
copy of a byte range of that file or an int8 range times its scales (numpy broadcasting), in
float32, exactly as onnxruntime's constant folding computes them. So the download grows by the
graph files only, the weights have one source (the model file, which Python keeps using as it is),
and the outputs are bit-identical to building the model file with "all" and the same pinned
dimensions (tests/python/test_web_graph.py, tests/web/webGraph.test.ts).

Measured (onnxruntime-web 1.31.1 WASM, 1 thread, fresh Node processes, load about 1-2):
denoiser build 335-526 ms for the int8 file with "all" against 57-145 ms for this form with
optimisation disabled, outputs bit-identical, steady step 1.8-3.1 vs 2.4-3.8 ms (noise); text
encoder 604-810 vs 339-418 ms, outputs bit-identical; decoder 377-454 ms for the fp32 file with
optimisation disabled (as the browser built it) vs 276-335 ms, run the same. The text encoder's
external buffer is 55 MB (its fp32 weights; the browser held them anyway once onnxruntime had folded
the int8 file).
"""

from __future__ import annotations

import hashlib
import tempfile
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
from onnx import TensorProto, numpy_helper
from onnx.external_data_helper import set_external_data

from mlct_export.web_optimize import ort_optimised, weight_chains

WEB_GRAPH_SUFFIX = ".web.onnx"
# Initializers at least this large go external; the rest stay in the graph file.
MIN_EXTERNAL_BYTES = 1024
# Each tensor starts at a multiple of this in the external buffer (typed-array views in the browser).
ALIGN = 16


def web_graph_name(source_file: str) -> str:
    """denoiser.int8.onnx -> denoiser.web.onnx, decoder.fp32.onnx -> decoder.web.onnx"""
    return source_file.split(".")[0] + WEB_GRAPH_SUFFIX


def weights_location(source_file: str) -> str:
    """The external data's file name inside the graph: a name only, never a file on a server."""
    return source_file.split(".")[0] + ".web.weights"


def _source_ranges(path: Path) -> tuple[onnx.ModelProto, dict[str, tuple[int, np.ndarray]]]:
    """Each initializer of the model file with its raw bytes' offset in it (found by search:
    an initializer whose bytes occur more than once is left out, as its place is ambiguous)."""
    blob = path.read_bytes()
    model = onnx.load_from_string(blob)
    ranges = {}
    for init in model.graph.initializer:
        raw = init.raw_data
        if len(raw) < 4:
            continue
        at = blob.find(raw)
        if at >= 0 and blob.find(raw, at + 1) < 0:
            ranges[init.name] = (at, numpy_helper.to_array(init))
    return model, ranges


def _folded_chains(model: onnx.ModelProto, ranges: dict) -> dict[str, tuple[str, str]]:
    """sha1 of each int8 weight chain's fp32 value (web_optimize.weight_chains) -> (values, scales)."""
    chains = {}
    for nodes, _, _ in weight_chains(model):
        cast, mul = nodes[0], nodes[1]
        scale = next(x for x in mul.input if x != cast.output[0])
        if cast.input[0] not in ranges or scale not in ranges:
            continue
        q, s = ranges[cast.input[0]][1], ranges[scale][1]
        if q.dtype != np.int8 or s.dtype != np.float32:
            continue
        value = (q.astype(np.float32) * s).astype(np.float32)
        chains[hashlib.sha1(value.tobytes()).hexdigest()] = (cast.input[0], scale)
    return chains


def web_graph(path: Path, out_dir: Path, fixed_dimensions: dict[str, int]) -> dict:
    """Writes `<key>.web.onnx` into out_dir and returns its manifest entry (file, bytes, sha256, the
    external buffer's name, size and sha256, the pinned dimensions, and each tensor's recipe)."""
    source, ranges = _source_ranges(path)
    chains = _folded_chains(source, ranges)
    by_bytes = {hashlib.sha1(a.tobytes()).hexdigest(): name for name, (_, a) in ranges.items()}
    graph = ort_optimised(source, "extended", fixed_dimensions)
    location = weights_location(path.name)
    buffer = bytearray()
    tensors = []
    for init in graph.graph.initializer:
        value = numpy_helper.to_array(init)
        if value.nbytes < MIN_EXTERNAL_BYTES or init.data_location == TensorProto.EXTERNAL:
            continue
        raw = value.tobytes()
        key = hashlib.sha1(raw).hexdigest()
        if key in by_bytes:
            at, _ = ranges[by_bytes[key]]
            recipe: dict = {"copy": [at, value.nbytes]}
        elif value.dtype == np.float32 and key in chains:
            q_name, s_name = chains[key]
            (q_at, q), (s_at, s) = ranges[q_name], ranges[s_name]
            recipe = {"values": q_at, "shape": list(q.shape), "scales": s_at, "scale_shape": list(s.shape)}
        else:
            continue  # transformed by a fusion: it stays in the graph file
        offset = -(-len(buffer) // ALIGN) * ALIGN
        buffer.extend(b"\0" * (offset - len(buffer)))
        buffer.extend(raw)
        tensors.append({"offset": offset, **recipe})
        init.raw_data = raw  # set_external_data wants raw_data, then it goes
        set_external_data(init, location, offset=offset, length=value.nbytes)
        for field in ("raw_data", "float_data", "int32_data", "int64_data"):
            init.ClearField(field)
        init.data_location = TensorProto.EXTERNAL
    out = out_dir / web_graph_name(path.name)
    blob = graph.SerializeToString()
    out.write_bytes(blob)
    return {
        "file": out.name,
        "bytes": len(blob),
        "sha256": hashlib.sha256(blob).hexdigest(),
        "weights": location,
        "weights_bytes": len(buffer),
        "weights_sha256": hashlib.sha256(bytes(buffer)).hexdigest(),
        "fixed_dimensions": dict(fixed_dimensions),
        "tensors": tensors,
    }


def external_weights(source: bytes, entry: dict) -> bytes:
    """The external buffer from the model file's bytes, by the entry's recipe (web/src/runtime/webGraph.ts
    does the same in the browser)."""
    out = bytearray(entry["weights_bytes"])
    for t in entry["tensors"]:
        if "copy" in t:
            at, size = t["copy"]
            data = source[at : at + size]
        else:
            q = np.frombuffer(source, np.int8, int(np.prod(t["shape"])), t["values"]).reshape(t["shape"])
            s = np.frombuffer(source, np.float32, int(np.prod(t["scale_shape"])), t["scales"])
            data = (q.astype(np.float32) * s.reshape(t["scale_shape"])).astype(np.float32).tobytes()
        out[t["offset"] : t["offset"] + len(data)] = data
    return bytes(out)


def web_session(models_dir: Path, entry: dict, source_file: str, **kwargs) -> ort.InferenceSession:
    """An onnxruntime session of the web graph with its weights rebuilt from the model file, built
    as the browser builds it (optimisation disabled): for tests and benchmarks."""
    source = (models_dir / source_file).read_bytes()
    with tempfile.TemporaryDirectory(prefix="mlct-web-graph-") as tmp:
        Path(tmp, entry["weights"]).write_bytes(external_weights(source, entry))
        graph = Path(tmp, entry["file"])
        graph.write_bytes((models_dir / entry["file"]).read_bytes())
        so = ort.SessionOptions()
        so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_DISABLE_ALL
        return ort.InferenceSession(str(graph), so, providers=["CPUExecutionProvider"], **kwargs)


def pinned_dimensions(key: str, entry: dict) -> dict[str, int]:
    """What web/src/runtime/modelSession.ts (fixedDimensionsOf) pins when it builds a model: each
    input's leading symbolic dimension to 1, except for the text encoder, whose batch stays free (a
    timeline encodes in batches). Written into the manifest as the web form's fixed_dimensions."""
    if key == "text_encoder":
        return {}
    return {s["shape"][0]: 1 for s in entry["inputs"] if s["shape"] and isinstance(s["shape"][0], str)}


# The graphs that get a web form: the denoiser and the decoder are on the first motion's path, the
# text encoder (built by the session helper, web/src/sessionHelper.ts) on the first typed prompt's.
# The cluster (1.8 MB, 2 MatMuls) builds in about 20 ms as it is.
WEB_GRAPH_KEYS = ("text_encoder", "denoiser", "decoder")


def add_web_graphs(models_dir: Path, models: dict) -> dict:
    """Writes the web form of each model of WEB_GRAPH_KEYS into models_dir and returns `models`
    with their `web_graph` entries (any older ones replaced, the other models' removed)."""
    for stale in Path(models_dir).glob("*" + WEB_GRAPH_SUFFIX):
        stale.unlink()
    out = {}
    for key, entry in models.items():
        entry = {k: v for k, v in entry.items() if k != "web_graph"}
        if key in WEB_GRAPH_KEYS:
            path = Path(models_dir) / entry["file"]
            entry["web_graph"] = web_graph(path, Path(models_dir), pinned_dimensions(key, entry))
        out[key] = entry
    return out


def refresh_web_graphs(models_dir: Path) -> Path:
    """Rewrites models_dir/manifest.json with the web forms recomputed from the model files beside it,
    every other key kept. No retraining, no new weights."""
    import json

    path = Path(models_dir) / "manifest.json"
    manifest = json.loads(path.read_text(encoding="utf-8"))
    manifest["models"] = add_web_graphs(Path(models_dir), manifest["models"])
    path.write_text(json.dumps(manifest, indent=2) + "\n", encoding="utf-8")
    return path
