"""Step 5 of `mlct export`: onnxruntime CPU latency per graph and precision, and the report under
bench/ (export.json, export.md) of sizes, parity and latency."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import onnxruntime as ort

from mlct.inference.generate import Generator
from mlct_export.parity import session

LATENCY_PROMPT = "a person waves the right hand in a tired way"


def time_model(sess: ort.InferenceSession, feeds: dict[str, np.ndarray], repeats: int = 30) -> float:
    for _ in range(3):
        sess.run(None, feeds)
    t = time.perf_counter()
    for _ in range(repeats):
        sess.run(None, feeds)
    return 1000 * (time.perf_counter() - t) / repeats


def _feeds(gen: Generator, omega: float, frames: int) -> dict[str, dict[str, np.ndarray]]:
    """Batch-1 inputs of each graph, as one generation feeds them."""
    assert gen.dictionary is not None
    n, d = gen.run.model.latent_tokens, gen.run.model.latent_dim
    e1 = gen.text.encode(["a person waves the right hand"])
    enc1, _ = gen.text.tokenize([LATENCY_PROMPT])
    return {
        "text_encoder": {
            "input_ids": enc1["input_ids"].numpy(),
            "attention_mask": enc1["attention_mask"].numpy(),
        },
        "cluster": {"embedding": e1},
        "denoiser": {
            "sample": np.random.default_rng(0).standard_normal((1, n, d)).astype(np.float32),
            "timestep": np.array([0.5], np.float32),
            "embedding": e1,
            "omega": np.array([omega], np.float32),
            "reference": gen.dictionary.reference(e1),
        },
        "decoder": {"latent": np.zeros((1, n, d), np.float32), "length": np.array([frames], np.int64)},
    }


def candidates(files32: dict[str, Path], files8: dict[str, Path]) -> list[tuple[str, str, Path | None]]:
    """(graph, precision, file or None) for every graph in both precisions, in report order."""
    return [(k, prec, p) for k in files32 for prec, p in (("fp32", files32[k]), ("int8", files8.get(k)))]


def latency(
    gen: Generator, files32: dict[str, Path], files8: dict[str, Path], omega: float, frames: int
) -> dict:
    feeds = _feeds(gen, omega, frames)
    return {
        f"{k}.{prec}.{threads}t": time_model(session(p, threads), feeds[k])
        for k, prec, p in candidates(files32, files8)
        if p is not None
        for threads in (1, 2)
    }


def sizes(files32: dict[str, Path], files8: dict[str, Path]) -> dict[str, int | None]:
    return {f"{k}.{prec}": (p.stat().st_size if p else None) for k, prec, p in candidates(files32, files8)}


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
