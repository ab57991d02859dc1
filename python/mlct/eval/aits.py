"""Average inference time per sentence (AITS): one prompt, batch 1, the longest motion (196 frames).

As in the paper's appendix E, generation is repeated and the mean reported; the first `warmup`
runs (allocator, lazy init, caches) are excluded. Per component: text encoder, clustering, each
denoiser step, decoder, and the end-to-end total (which also holds tokenising, noise and sampler
arithmetic). The per-component numbers come from each pipeline's own stage timers:
mlct.inference.generate's timings_ms for PyTorch (its decoder time includes features -> joints) and
mlct.inference.onnx_pipeline's Timings for onnxruntime (its decoder outputs joints directly).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from mlct.data.skeleton import FPS, MAX_FRAMES


@dataclass(frozen=True)
class Aits:
    backend: str
    total_s: float  # mean end-to-end seconds per sentence
    total_std_s: float
    repeats: int
    warmup: int
    text_encoder_ms: float | None = None
    cluster_ms: float | None = None
    denoiser_steps_ms: tuple[float, ...] | None = None  # mean per step index
    decoder_ms: float | None = None

    def as_dict(self) -> dict:
        return asdict(self)

    @staticmethod
    def of(backend: str, totals_s, warmup: int, text_ms, cluster_ms, steps_ms, decode_ms) -> Aits:
        """Means (and the totals' spread) of per-run stage timings."""
        return Aits(backend, float(np.mean(totals_s)), float(np.std(totals_s)), len(totals_s), warmup,
                    float(np.mean(text_ms)), float(np.mean(cluster_ms)),
                    tuple(float(v) for v in np.mean(steps_ms, axis=0)), float(np.mean(decode_ms)))


def time_pytorch(generator, prompt: str, nfe: int, omega: float, repeats: int, warmup: int) -> Aits:
    """AITS of a mlct.inference.generate.Generator (threads as the caller set them), batch 1, 196 frames."""
    for seed in range(warmup):
        generator.generate([prompt], [MAX_FRAMES], nfe, omega, seed)
    seconds, timings = [], []
    for k in range(repeats):
        start = time.perf_counter()
        result = generator.generate([prompt], [MAX_FRAMES], nfe, omega, warmup + k)
        seconds.append(time.perf_counter() - start)
        timings.append(result.timings_ms)
    # one "step<k>_ms" per denoiser call (k from 1), whatever the sampler
    steps = [[t[f"step{i + 1}_ms"] for i in range(sum(key.startswith("step") for key in t))] for t in timings]
    return Aits.of("pytorch-cpu", seconds, warmup, [t["text_ms"] for t in timings],
                   [t["cluster_ms"] for t in timings], steps, [t["decode_ms"] for t in timings])


def time_onnx(models_dir: Path, prompt: str, nfe: int, omega: float, repeats: int, warmup: int,
              threads: int) -> Aits:
    """AITS of the exported ONNX models through mlct.inference.onnx_pipeline on the CPU provider."""
    from mlct.inference.onnx_pipeline import OnnxPipeline

    pipeline = OnnxPipeline(models_dir, threads=threads)
    seconds = MAX_FRAMES / FPS
    for seed in range(warmup):
        pipeline.generate(prompt, nfe, omega, seconds, seed)
    timings = [pipeline.generate(prompt, nfe, omega, seconds, warmup + k).timings for k in range(repeats)]
    return Aits.of("onnxruntime-cpu", np.array([t.total_ms for t in timings]) / 1e3, warmup,
                   [t.text_ms for t in timings], [t.cluster_ms for t in timings],
                   [t.denoiser_ms for t in timings], [t.decode_ms for t in timings])
