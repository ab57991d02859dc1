"""`mlct export --run runs/ct_cpu --out public/models/`: ONNX (opset 17) for the text encoder,
the cluster reference, the denoiser step and the decoder; weight-only int8 per model where the
parity numbers allow it; the manifest; a parity and size report under bench/.

Per-model precision rule: int8 (weight-only, blockwise) is kept when the end-to-end check passes:
text embedding cosine >= 0.98 for the text encoder, and mean joint error <= 10 mm over the
parity prompts for the denoiser and decoder; otherwise the fp32 graph ships.
"""

from __future__ import annotations

import argparse
import datetime as dt
import hashlib
import json
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
import torch
from tqdm import tqdm

from mlct import SHIPPED_RUN_DIR
from mlct.data.skeleton import FPS, MAX_FRAMES, SMPL22, SMPL22_TPOSE
from mlct.inference.onnx_pipeline import denoiser_step
from mlct.models import sampler as S
from mlct_export.graphs import ClusterGraph, DecoderGraph, DenoiserGraph
from mlct_export.web_optimize import optimize_file

OPSET = 17
MAX_TOKENS_SHIPPED = 128  # = mlct.models.text.MAX_TOKENS, the manifest's text.max_tokens
PARITY_PROMPTS = [
    "a person walks forward",
    "a person waves the right hand in a tired way",
    "someone runs forward",
    "a person raises both hands",
    "an elderly person walks and turns left",
    "a person bows politely",
    "a person waves the left hand",
    "a happy person waves goodbye",
    "someone raises the right hand",
    "a man walks backwards",
    "a woman dashes forward",
    "a person kicks",
    "a person throws a punch",
    "a person walks to the right",
    "an exhausted person runs",
    "a feminine person waves both hands",
    "a person walks while turning right",
    "a youthful person raises the left hand",
    "a person dances",
    "",
]
EXAMPLES = [
    "a person waves the right hand in a tired way",
    "a person walks forward",
    "an elderly person walks and turns left",
    "someone runs forward energetically",
    "a person raises both hands",
    "a person bows politely",
    "a happy person waves goodbye",
    "a woman waves the left hand gracefully",
]
ATTRIBUTION = (
    "Models trained on the Bandai Namco Research Motion dataset (Bandai Namco Research Inc., "
    "CC BY-NC 4.0): non-commercial use only, with attribution."
)


def sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def git_commit() -> str:
    try:
        return subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def export_graph(
    module: torch.nn.Module,
    args: tuple,
    path: Path,
    inputs: list[str],
    outputs: list[str],
    dynamic: dict[str, dict[int, str]],
) -> None:
    torch.backends.mha.set_fastpath_enabled(False)  # the fused path cannot be traced (TOOLCHAIN.md)
    module.eval()
    with torch.no_grad():
        torch.onnx.export(
            module,
            args,
            str(path),
            input_names=inputs,
            output_names=outputs,
            dynamic_axes=dynamic,
            opset_version=OPSET,
            dynamo=False,
            do_constant_folding=True,
        )
    onnx.checker.check_model(onnx.load(str(path)))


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


def session(path: Path, threads: int = 1) -> ort.InferenceSession:
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    return ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])


def io_spec(path: Path) -> tuple[list[dict], list[dict]]:
    m = onnx.load(str(path))

    def spec(v) -> dict:
        t = v.type.tensor_type
        dims = [d.dim_param or d.dim_value for d in t.shape.dim]
        return {
            "name": v.name,
            "dtype": onnx.helper.tensor_dtype_to_np_dtype(t.elem_type).name,
            "shape": dims,
        }

    init = {i.name for i in m.graph.initializer}
    return [spec(v) for v in m.graph.input if v.name not in init], [spec(v) for v in m.graph.output]


def time_model(sess: ort.InferenceSession, feeds: dict[str, np.ndarray], repeats: int = 30) -> float:
    for _ in range(3):
        sess.run(None, feeds)
    t = time.perf_counter()
    for _ in range(repeats):
        sess.run(None, feeds)
    return 1000 * (time.perf_counter() - t) / repeats


class OrtRunner:
    """The exported pipeline on onnxruntime, for choosing precisions (the product's runner is
    mlct.inference.onnx_pipeline, which reads the manifest)."""

    def __init__(self, files: dict[str, Path], threads: int = 1):
        self.s = {k: session(p, threads) for k, p in files.items()}

    def embed(self, ids: np.ndarray, mask: np.ndarray) -> np.ndarray:
        return self.s["text_encoder"].run(None, {"input_ids": ids, "attention_mask": mask})[0]

    def generate(self, emb: np.ndarray, noise: np.ndarray, nfe: int, omega: float, frames: int) -> np.ndarray:
        ref = self.s["cluster"].run(None, {"embedding": emb})[0]
        denoise = denoiser_step(self.s["denoiser"], emb, omega, ref)
        z = S.sample(S.Schedule(), denoise, noise, nfe).latent.astype(np.float32)
        return self.s["decoder"].run(None, {"latent": z, "length": np.array([frames], np.int64)})[0][0]


def export(
    run_dir: Path, out: Path, bench_dir: Path, nfe: int = 2, omega: float = 4.0, seconds: float = 4.0
) -> dict:
    from mlct.inference.generate import Generator
    from mlct.inference.noise import generation_noise
    from mlct.models.text import model_dir

    torch.set_num_threads(1)
    gen = Generator(run_dir)
    n, d = gen.run.model.latent_tokens, gen.run.model.latent_dim
    if gen.dictionary is None:
        raise ValueError(
            "the browser pipeline needs clustering guidance; export a run with cluster_guidance on"
        )
    work = Path(tempfile.mkdtemp(prefix="mlct-export-"))
    files32 = {k: work / f"{k}.fp32.onnx" for k in ("text_encoder", "cluster", "denoiser", "decoder")}
    # 1. fp32 graphs
    ids = gen.text.tokenize(["a person waves the right hand"])[0]
    export_graph(
        gen.text.model,
        (ids["input_ids"], ids["attention_mask"]),
        files32["text_encoder"],
        ["input_ids", "attention_mask"],
        ["embedding"],
        {
            "input_ids": {0: "batch", 1: "tokens"},
            "attention_mask": {0: "batch", 1: "tokens"},
            "embedding": {0: "batch"},
        },
    )
    cluster = ClusterGraph(gen.dictionary.keys, gen.dictionary.values, gen.dictionary.scale)
    emb = torch.from_numpy(gen.text.encode(["a person waves the right hand"]))
    export_graph(
        cluster,
        (emb,),
        files32["cluster"],
        ["embedding"],
        ["reference"],
        {"embedding": {0: "batch"}, "reference": {0: "batch"}},
    )
    den = DenoiserGraph(gen.model)
    x = torch.randn(1, n, d)
    den_args = (x, torch.tensor([0.5]), emb, torch.tensor([4.0]), cluster(emb))
    export_graph(
        den,
        den_args,
        files32["denoiser"],
        ["sample", "timestep", "embedding", "omega", "reference"],
        ["denoised"],
        {k: {0: "batch"} for k in ("sample", "timestep", "embedding", "omega", "reference", "denoised")},
    )
    dec = DecoderGraph(gen.ae, gen.mean, gen.std)
    export_graph(
        dec,
        (torch.rand(1, n, d) * 2 - 1, torch.tensor([80])),
        files32["decoder"],
        ["latent", "length"],
        ["joints"],
        {"latent": {0: "batch"}, "length": {0: "batch"}, "joints": {0: "batch", 1: "frames"}},
    )

    # 1b. onnxruntime's basic graph optimisations, once, here instead of in every browser at
    # load (export/mlct_export/web_optimize.py: ~12-15 % less session-creation time, outputs unchanged);
    # everything below, parity included, measures these optimised graphs
    for p in tqdm(files32.values(), desc="optimise graphs", unit="model"):
        optimize_file(p, p)

    # 2. fp32 parity against PyTorch (max abs error)
    fp32_err: dict[str, float] = {}
    rng = np.random.default_rng(0)
    r32 = OrtRunner(files32)
    with torch.no_grad():
        enc, _ = gen.text.tokenize(PARITY_PROMPTS[:8])
        e_t = gen.text.model(enc["input_ids"], enc["attention_mask"]).numpy()
        e_o = r32.s["text_encoder"].run(
            None, {"input_ids": enc["input_ids"].numpy(), "attention_mask": enc["attention_mask"].numpy()}
        )[0]
        fp32_err["text_encoder"] = float(np.abs(e_t - e_o).max())
        ref_t = cluster(torch.from_numpy(e_t)).numpy()
        fp32_err["cluster"] = float(np.abs(ref_t - r32.s["cluster"].run(None, {"embedding": e_t})[0]).max())
        xb = rng.standard_normal((8, n, d)).astype(np.float32)
        tb = np.array(gen.schedule.grid, np.float32)[rng.integers(0, 25, 8)]
        ob = rng.uniform(0, 8, 8).astype(np.float32)
        s_t = den(
            torch.from_numpy(xb),
            torch.from_numpy(tb),
            torch.from_numpy(e_t),
            torch.from_numpy(ob),
            torch.from_numpy(ref_t),
        ).numpy()
        s_o = r32.s["denoiser"].run(
            None, {"sample": xb, "timestep": tb, "embedding": e_t, "omega": ob, "reference": ref_t}
        )[0]
        fp32_err["denoiser"] = float(np.abs(s_t - s_o).max())
        zb = np.clip(rng.standard_normal((4, n, d)) * 0.5, -1, 1).astype(np.float32)
        lb = np.array([196, 80, 40, 20], np.int64)
        j_t = dec(torch.from_numpy(zb), torch.from_numpy(lb)).numpy()
        j_o = r32.s["decoder"].run(None, {"latent": zb, "length": lb})[0]
        fp32_err["decoder"] = float(np.abs(j_t - j_o).max())

    # 3. int8 candidates
    files8 = {k: work / f"{k}.int8.onnx" for k in ("text_encoder", "denoiser", "decoder")}
    for k, p in files8.items():
        quantize_int8(files32[k], p)
        optimize_file(p, p)  # folds the int8 graph's own shape arithmetic; its weight chains stay int8

    # 4. whole pipeline, text -> joints, for 20 prompts with fixed noise, per precision choice
    frames = int(round(seconds * FPS))
    torch_runs = []
    for k, prompt in enumerate(PARITY_PROMPTS):
        g = gen.generate([prompt], [frames], nfe, omega, seed=k)
        torch_runs.append(g)

    def pipeline_error(files: dict[str, Path]) -> dict[str, float]:
        r = OrtRunner(files)
        cos, err = [], []
        for k, prompt in enumerate(PARITY_PROMPTS):
            enc, _ = gen.text.tokenize([prompt.strip()])
            e = r.embed(enc["input_ids"].numpy(), enc["attention_mask"].numpy())
            if not prompt.strip():
                e = gen.empty[None].astype(np.float32)
            with torch.no_grad():
                e_ref = (
                    gen.text.model(enc["input_ids"], enc["attention_mask"]).numpy() if prompt.strip() else e
                )
            cos.append(float((e * e_ref).sum() / np.linalg.norm(e) / np.linalg.norm(e_ref)))
            noise = generation_noise(k, nfe, (1, n, d))
            j = r.generate(e, noise, nfe, omega, frames)
            err.append(float(np.linalg.norm(j - torch_runs[k].joints[0], axis=-1).mean() * 1000))
        return {
            "text_cosine_min": min(cos),
            "text_cosine_mean": float(np.mean(cos)),
            "joint_error_mm_mean": float(np.mean(err)),
            "joint_error_mm_median": float(np.median(err)),
            "joint_error_mm_max": float(np.max(err)),
            "worst_prompt": PARITY_PROMPTS[int(np.argmax(err))],
        }

    variants = {
        "fp32": dict(files32),
        "int8_text": files32 | {"text_encoder": files8["text_encoder"]},
        "int8_text_denoiser": files32
        | {"text_encoder": files8["text_encoder"], "denoiser": files8["denoiser"]},
        "int8_text_decoder": files32 | {"text_encoder": files8["text_encoder"], "decoder": files8["decoder"]},
        "int8_all": files32 | files8,
    }
    parity = {name: pipeline_error(f) for name, f in variants.items()}
    choice = {
        "text_encoder": "int8" if parity["int8_text"]["text_cosine_min"] >= 0.98 else "fp32",
        "cluster": "fp32",
    }
    choice["denoiser"] = "int8" if parity["int8_text_denoiser"]["joint_error_mm_mean"] <= 10 else "fp32"
    choice["decoder"] = "int8" if parity["int8_text_decoder"]["joint_error_mm_mean"] <= 10 else "fp32"
    if choice["denoiser"] == choice["decoder"] == "int8" and parity["int8_all"]["joint_error_mm_mean"] > 10:
        choice["decoder"] = "fp32"  # the two errors compound; keep the larger-error model in fp32
    chosen = {k: (files8[k] if v == "int8" else files32[k]) for k, v in choice.items()}
    shipped = variants["fp32"] | chosen
    parity["shipped"] = pipeline_error(shipped)

    # 5. latency per model on onnxruntime CPU, batch 1
    e1 = gen.text.encode(["a person waves the right hand"])
    enc1, _ = gen.text.tokenize(["a person waves the right hand in a tired way"])
    feeds = {
        "text_encoder": {
            "input_ids": enc1["input_ids"].numpy(),
            "attention_mask": enc1["attention_mask"].numpy(),
        },
        "cluster": {"embedding": e1},
        "denoiser": {
            "sample": rng.standard_normal((1, n, d)).astype(np.float32),
            "timestep": np.array([0.5], np.float32),
            "embedding": e1,
            "omega": np.array([4.0], np.float32),
            "reference": gen.dictionary.reference(e1),
        },
        "decoder": {"latent": np.zeros((1, n, d), np.float32), "length": np.array([frames], np.int64)},
    }
    latency = {}
    for k in files32:
        for prec, p in (("fp32", files32[k]), ("int8", files8.get(k))):
            if p is None:
                continue
            for threads in (1, 2):
                latency[f"{k}.{prec}.{threads}t"] = time_model(session(p, threads), feeds[k])

    # 6. ship: chosen files, tokenizer, manifest
    out.mkdir(parents=True, exist_ok=True)
    for stale in out.glob("*.onnx"):
        stale.unlink()
    models = {}
    for k, p in shipped.items():
        name = f"{k}.{choice[k]}.onnx"
        shutil.copyfile(p, out / name)
        inputs, outputs = io_spec(out / name)
        models[k] = {
            "file": name,
            "bytes": (out / name).stat().st_size,
            "sha256": sha256(out / name),
            "precision": choice[k],
            "inputs": inputs,
            "outputs": outputs,
        }
    tok = json.loads((model_dir() / "tokenizer.json").read_text(encoding="utf-8"))
    tok["padding"] = None  # the package pads every prompt to 128 tokens; batch-1 inference needs none
    tok["truncation"] = {
        "max_length": MAX_TOKENS_SHIPPED,
        "strategy": "LongestFirst",
        "stride": 0,
        "direction": "Right",
    }
    (out / "tokenizer.json").write_text(json.dumps(tok, ensure_ascii=False), encoding="utf-8")
    shutil.copyfile(model_dir() / "tokenizer_config.json", out / "tokenizer_config.json")
    sizes = {
        f"{k}.{prec}": (p.stat().st_size if p else None)
        for k in files32
        for prec, p in (("fp32", files32[k]), ("int8", files8.get(k)))
    }
    manifest = build_manifest(gen, models, out)
    (out / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")
    report = {
        "run": str(run_dir),
        "steps_trained": gen.steps_trained,
        "nfe": nfe,
        "omega": omega,
        "seconds": seconds,
        "prompts": len(PARITY_PROMPTS),
        "fp32_max_abs_error": fp32_err,
        "sizes_bytes": sizes,
        "pipeline": parity,
        "precision": choice,
        "ort_latency_ms": latency,
        "shipped_total_bytes": sum(m["bytes"] for m in models.values())
        + sum((out / f).stat().st_size for f in ("tokenizer.json", "tokenizer_config.json")),
    }
    write_report(report, bench_dir)
    shutil.rmtree(work, ignore_errors=True)
    return report


def bone_lengths_from_corpus(data: str) -> np.ndarray:
    from mlct.data.corpus import load_split

    recs = load_split(data, "train", with_joints=True)
    lengths = [
        SMPL22.bone_lengths(r.joints) for r in recs[:: max(1, len(recs) // 200)] if r.joints is not None
    ]
    return np.median(np.stack(lengths), axis=0)


def build_manifest(gen, models: dict, out: Path) -> dict:
    from mlct.models.text import MAX_TOKENS

    ae_data = json.loads((Path(gen.run.ae_run) / "config.json").read_text())["data"]
    rest = SMPL22.rest_pose(bone_lengths_from_corpus(ae_data), SMPL22_TPOSE)
    rest[:, 1] -= rest[:, 1].min()  # feet on the floor
    sched = S.Schedule()
    tr = gen.run.train
    return {
        "format_version": 1,
        "name": f"mlct-{gen.run.name}",
        "created": dt.datetime.now(dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "git_commit": git_commit(),
        "licence": {"code": "Apache-2.0", "models": "CC BY-NC 4.0", "attribution": ATTRIBUTION},
        "training_data": (
            "Bandai Namco Research Motion dataset 1 and 2 (3,070 BVH clips, 3.8 h), retargeted to "
            "the 22-joint HumanML3D skeleton; captions written from its action and style labels."
        ),
        "motion": {
            "fps": FPS,
            "min_frames": FPS,
            "max_frames": MAX_FRAMES,
            "joint_names": list(SMPL22.joint_names),
            "parents": list(SMPL22.parents),
            "rest_pose": [[round(float(v), 5) for v in p] for p in rest],
            "feature_dim": SMPL22.feature_dim,
        },
        "latent": {
            "tokens": gen.run.model.latent_tokens,
            "dim": gen.run.model.latent_dim,
            "levels": gen.ae.cfg.levels,
        },
        "text": {
            "embedding_dim": 384,
            "max_tokens": MAX_TOKENS,
            "tokenizer": "tokenizer.json",
            "tokenizer_config": "tokenizer_config.json",
            "unconditional_prompt": "",
        },
        "sampler": {k: v for k, v in sched.to_dict().items()},
        "controls": {
            "nfe": {"min": 1, "max": 8, "default": 2},
            "omega": {
                "min": tr.omega_min if tr.omega_sampling else tr.omega,
                "max": tr.omega_max if tr.omega_sampling else tr.omega,
                "default": tr.omega,
                "step": 0.5,
            },
            "seconds": {"min": 1.0, "max": MAX_FRAMES / FPS, "default": 4.0, "step": 0.1},
            "seed": {"min": 0, "max": 4294967295, "default": 0},
        },
        "models": models,
        "examples": EXAMPLES,
    }


def write_report(report: dict, bench_dir: Path) -> None:
    bench_dir.mkdir(parents=True, exist_ok=True)
    (bench_dir / "export.json").write_text(json.dumps(report, indent=2) + "\n")
    mb = lambda b: f"{b / 1e6:.2f}" if b else "-"  # noqa: E731
    lines = [
        "# Export: sizes, parity, latency",
        "",
        f"Run `{report['run']}` ({report['steps_trained']} steps); pipeline checks over {report['prompts']} prompts "  # noqa: E501
        f"at NFE {report['nfe']}, omega {report['omega']}, {report['seconds']} s, fixed noise (seed = prompt index). "  # noqa: E501
        "Produced by `mlct export`.",
        "",
        "| model | fp32 MB | int8 MB | shipped | fp32 vs PyTorch max abs error |",
        "|---|---|---|---|---|",
    ]
    for k in ("text_encoder", "cluster", "denoiser", "decoder"):
        lines.append(
            f"| {k} | {mb(report['sizes_bytes'][f'{k}.fp32'])} | {mb(report['sizes_bytes'].get(f'{k}.int8'))} "  # noqa: E501
            f"| {report['precision'][k]} | {report['fp32_max_abs_error'][k]:.2e} |"
        )
    lines += [
        "",
        f"Shipped total: {report['shipped_total_bytes'] / 1e6:.1f} MB (models + tokenizer).",
        "",
        "| pipeline variant | text cosine min | text cosine mean | joint error mean (mm) | median (mm) "
        "| max (mm) | worst prompt |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, p in report["pipeline"].items():
        lines.append(
            f"| {name} | {p['text_cosine_min']:.4f} | {p['text_cosine_mean']:.4f} | "
            f"{p['joint_error_mm_mean']:.2f} | {p['joint_error_mm_median']:.2f} "
            f"| {p['joint_error_mm_max']:.2f} "
            f"| {p['worst_prompt']!r} |"
        )
    lines += [
        "",
        "onnxruntime CPU latency per call, batch 1 (ms):",
        "",
        "| model | precision | 1 thread | 2 threads |",
        "|---|---|---|---|",
    ]
    lat = report["ort_latency_ms"]
    for k in ("text_encoder", "cluster", "denoiser", "decoder"):
        for prec in ("fp32", "int8"):
            if f"{k}.{prec}.1t" in lat:
                lines.append(f"| {k} | {prec} | {lat[f'{k}.{prec}.1t']:.2f} | {lat[f'{k}.{prec}.2t']:.2f} |")
    (bench_dir / "export.md").write_text("\n".join(lines) + "\n")


def _cmd_export(args: argparse.Namespace) -> int:
    rep = export(Path(args.run), Path(args.out), Path(args.bench))
    print(
        f"export: precision {rep['precision']}; shipped {rep['shipped_total_bytes'] / 1e6:.1f} MB; "
        f"pipeline joint error {rep['pipeline']['shipped']['joint_error_mm_mean']:.2f} mm; "
        f"report {Path(args.bench) / 'export.md'}"
    )
    from mlct_export.make_vectors import write_vectors

    for p in write_vectors(Path(args.out), Path(args.vectors), Path(args.run)):
        print(f"wrote {p}")
    return 0


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("export", help="ONNX + int8 models, manifest and test vectors for the browser")
    p.add_argument("--run", default=SHIPPED_RUN_DIR, help="stage-2 run folder (the shipped one)")
    p.add_argument("--out", default="public/models")
    p.add_argument("--bench", default="bench")
    p.add_argument("--vectors", default="tests/vectors")
    p.set_defaults(func=_cmd_export)
