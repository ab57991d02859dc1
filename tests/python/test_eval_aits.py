"""AITS aggregation over stand-in pipelines with known per-stage timings."""

import types

import pytest

from mlct.data.skeleton import MAX_FRAMES
from mlct.eval import aits


class FakeGenerator:
    def __init__(self) -> None:
        self.calls = []

    def generate(self, texts, lengths, nfe, omega, seed):
        self.calls.append((texts, lengths, nfe, omega, seed))
        steps = {f"step{k + 1}_ms": float(k + 1) for k in range(nfe)}
        return types.SimpleNamespace(timings_ms={"text_ms": 4.0, "cluster_ms": 0.5, "decode_ms": 3.0} | steps)


def test_pytorch_aits_excludes_warmup_and_averages_each_step():
    generator = FakeGenerator()
    result = aits.time_pytorch(generator, "a person walks", nfe=3, omega=4.0, repeats=5, warmup=2)
    assert len(generator.calls) == 7
    assert all(c[0] == ["a person walks"] and c[1] == [MAX_FRAMES] for c in generator.calls)
    assert [c[4] for c in generator.calls] == list(range(7))  # a fresh seed per run
    assert result.repeats == 5 and result.warmup == 2
    assert result.denoiser_steps_ms == (1.0, 2.0, 3.0)
    assert (result.text_encoder_ms, result.cluster_ms, result.decoder_ms) == (4.0, 0.5, 3.0)
    assert result.total_s >= 0.0


def test_onnx_aits_reads_the_pipeline_timers(monkeypatch):
    made = []

    class FakePipeline:
        def __init__(self, models_dir, threads=None):
            made.append((models_dir, threads))
            self.seconds = []

        def generate(self, prompt, nfe, omega, seconds, seed):
            self.seconds.append(seconds)
            timings = types.SimpleNamespace(
                text_ms=10.0, cluster_ms=1.0, denoiser_ms=(2.0,) * nfe, decode_ms=5.0, total_ms=20.0 + seed
            )
            return types.SimpleNamespace(timings=timings)

    monkeypatch.setattr("mlct.inference.onnx_pipeline.OnnxPipeline", FakePipeline)
    result = aits.time_onnx("models", "a bow", nfe=2, omega=4.0, repeats=2, warmup=1, threads=1)
    assert made == [("models", 1)]
    assert result.backend == "onnxruntime-cpu"
    assert result.denoiser_steps_ms == (2.0, 2.0)
    assert result.total_s == pytest.approx((21.0 + 22.0) / 2 / 1e3)  # seeds 1 and 2 after one warm-up
