"""Step 3 of `mlct export`: how far the ONNX graphs are from the PyTorch run, and the precision rule.

Per graph: each fp32 graph against the module it was traced from (max abs error). Per pipeline:
text -> joints through mlct.inference.onnx_pipeline.OnnxPipeline, the runner the app and `mlct generate`
use, on a models folder written as it would ship, against the run's Generator over PARITY_PROMPTS
with the same seeded noise. int8 (weight-only) is kept where the end-to-end check passes: text
embedding cosine >= TEXT_COSINE_MIN for the text encoder, mean joint error <= JOINT_ERROR_MM over
the prompts for the denoiser and decoder; otherwise the fp32 graph ships.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import onnxruntime as ort
import torch

from mlct.inference.generate import Generator
from mlct.inference.onnx_pipeline import OnnxPipeline, is_blank
from mlct_export.manifest import write_models_folder
from mlct_export.trace import Traced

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
TEXT_COSINE_MIN = 0.98
JOINT_ERROR_MM = 10.0
Reference = list[tuple[np.ndarray, np.ndarray]]  # per prompt: PyTorch text condition (1, 384), joints


def session(path: Path, threads: int = 1) -> ort.InferenceSession:
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    return ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])


def _max_abs(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max())


@torch.no_grad()
def fp32_errors(gen: Generator, traced: Traced) -> dict[str, float]:
    """Each fp32 graph against its PyTorch module on a fixed random batch (max abs error)."""
    s = {k: session(p) for k, p in traced.files.items()}
    rng = np.random.default_rng(0)
    n, d = gen.run.model.latent_tokens, gen.run.model.latent_dim
    enc, _ = gen.text.tokenize(PARITY_PROMPTS[:8])
    ids, mask = enc["input_ids"].numpy(), enc["attention_mask"].numpy()
    e_t = gen.text.model(enc["input_ids"], enc["attention_mask"]).numpy()
    err = {
        "text_encoder": _max_abs(
            e_t, s["text_encoder"].run(None, {"input_ids": ids, "attention_mask": mask})[0]
        )
    }
    ref_t = traced.cluster(torch.from_numpy(e_t)).numpy()
    err["cluster"] = _max_abs(ref_t, s["cluster"].run(None, {"embedding": e_t})[0])
    xb = rng.standard_normal((8, n, d)).astype(np.float32)
    tb = np.array(gen.schedule.grid, np.float32)[rng.integers(0, gen.schedule.N, 8)]
    ob = rng.uniform(0, 8, 8).astype(np.float32)
    feeds = {"sample": xb, "timestep": tb, "embedding": e_t, "omega": ob, "reference": ref_t}
    s_t = traced.denoiser(*(torch.from_numpy(v) for v in feeds.values())).numpy()
    err["denoiser"] = _max_abs(s_t, s["denoiser"].run(None, feeds)[0])
    zb = np.clip(rng.standard_normal((4, n, d)) * 0.5, -1, 1).astype(np.float32)
    lb = np.array([196, 80, 40, 20], np.int64)
    j_t = traced.decoder(torch.from_numpy(zb), torch.from_numpy(lb)).numpy()
    err["decoder"] = _max_abs(j_t, s["decoder"].run(None, {"latent": zb, "length": lb})[0])
    return err


@torch.no_grad()
def torch_reference(gen: Generator, nfe: int, omega: float, frames: int) -> Reference:
    """The PyTorch run's text condition and joints per parity prompt, seed = the prompt's index."""
    out = []
    for k, prompt in enumerate(PARITY_PROMPTS):
        joints = gen.generate([prompt], [frames], nfe, omega, seed=k).joints[0]
        condition = gen.empty[None] if is_blank(prompt) else gen.embed([prompt.strip()])[0]
        out.append((condition, joints))
    return out


def pipeline_error(models_dir: Path, reference: Reference, nfe: int, omega: float, seconds: float) -> dict:
    """Text cosine and joint error (mm) of the models folder's OnnxPipeline against the reference."""
    pipe = OnnxPipeline(models_dir, threads=1)
    cos, err = [], []
    for k, (prompt, (e_ref, j_ref)) in enumerate(zip(PARITY_PROMPTS, reference, strict=True)):
        res = pipe.generate(prompt, nfe, omega, seconds, k)
        e = res.embedding
        cos.append(float((e * e_ref).sum() / np.linalg.norm(e) / np.linalg.norm(e_ref)))
        err.append(float(np.linalg.norm(res.joints - j_ref, axis=-1).mean() * 1000))
    return {
        "text_cosine_min": min(cos),
        "text_cosine_mean": float(np.mean(cos)),
        "joint_error_mm_mean": float(np.mean(err)),
        "joint_error_mm_median": float(np.median(err)),
        "joint_error_mm_max": float(np.max(err)),
        "worst_prompt": PARITY_PROMPTS[int(np.argmax(err))],
    }


def variants(files32: dict[str, Path], files8: dict[str, Path]) -> dict[str, dict[str, Path]]:
    """The precision mixes the rule compares: all fp32, then int8 added one graph at a time."""
    text8 = {"text_encoder": files8["text_encoder"]}
    return {
        "fp32": dict(files32),
        "int8_text": files32 | text8,
        "int8_text_denoiser": files32 | text8 | {"denoiser": files8["denoiser"]},
        "int8_text_decoder": files32 | text8 | {"decoder": files8["decoder"]},
        "int8_all": files32 | files8,
    }


def measure_variants(
    mixes: dict[str, dict[str, Path]], manifest: dict, work: Path, reference: Reference, controls: tuple
) -> dict[str, dict]:
    """pipeline_error of each mix, each written as a models folder of hard links under `work`."""
    out = {}
    for name, graphs in mixes.items():
        write_models_folder(work / name, graphs, manifest, link=True)
        out[name] = pipeline_error(work / name, reference, *controls)
    return out


def choose_precision(parity: dict[str, dict]) -> dict[str, str]:
    choice = {
        "text_encoder": "int8" if parity["int8_text"]["text_cosine_min"] >= TEXT_COSINE_MIN else "fp32",
        "cluster": "fp32",
    }
    for key in ("denoiser", "decoder"):
        passes = parity[f"int8_text_{key}"]["joint_error_mm_mean"] <= JOINT_ERROR_MM
        choice[key] = "int8" if passes else "fp32"
    if (
        choice["denoiser"] == choice["decoder"] == "int8"
        and parity["int8_all"]["joint_error_mm_mean"] > JOINT_ERROR_MM
    ):
        choice["decoder"] = "fp32"  # the two errors compound; keep the larger-error model in fp32
    return choice
