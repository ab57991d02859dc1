"""The evaluation protocol and the bench on a tiny fixture, with stand-in generators."""

import json
import sys
import types
from pathlib import Path

import numpy as np
import pytest
import torch
from test_eval_train import HashEmbedder, write_fixture

from mlct.data.corpus import load_split
from mlct.eval.bench import BenchConfig, run_bench
from mlct.eval.evaluator import Evaluator, motion_view
from mlct.eval.model import EvaluatorConfig, RetrievalModel
from mlct.eval.protocol import ProtocolConfig, ProtocolSizes, evaluate
from mlct.eval.rows import MAIN_RUN

torch.set_num_threads(1)
SMALL = EvaluatorConfig(movement_dim=16, hidden_dim=16)


class NoiseGenerator:
    """Random features of the requested lengths, shifted away from the fixture's N(0, 1) motions."""

    def __init__(self) -> None:
        self.calls: list[tuple[list[str], list[int], int]] = []

    def check_controls(self, nfe: int, omega: float) -> None:
        if not 0.0 <= omega <= 8.0:
            raise ValueError(f"omega must be in [0.0, 8.0], got {omega}")

    def generate(self, texts, lengths, nfe=1, omega=0.0, seed=0, cache_text=False):
        """The shape of mlct.inference.generate.Generation: features plus per-stage timings."""
        self.calls.append((list(texts), list(lengths), seed))
        rng = np.random.default_rng(seed)
        features = [rng.normal(3.0, 1.0, size=(n, 263)).astype(np.float32) for n in lengths]
        timings = {"text_ms": 1.0, "cluster_ms": 0.1, "decode_ms": 2.0} | {
            f"step{k + 1}_ms": 0.5 for k in range(nfe)
        }
        return types.SimpleNamespace(features=features, timings_ms=timings)


@pytest.fixture
def setup(tmp_path: Path):
    root = write_fixture(tmp_path / "hml", train=8, val=4, test=40)
    torch.manual_seed(0)
    evaluator = Evaluator(RetrievalModel(SMALL), np.zeros(263), np.ones(263), HashEmbedder())
    return root, evaluator, load_split(root, "test")


def test_sizes_scale_to_the_split():
    sizes = ProtocolSizes.for_split(624, ProtocolConfig())
    assert (sizes.diversity_times, sizes.mm_texts, sizes.mm_repeats, sizes.mm_times) == (300, 62, 30, 10)
    assert ProtocolSizes.for_split(40, ProtocolConfig()).diversity_times == 20


def test_real_row_has_every_metric_but_multimodality(setup):
    _, evaluator, test = setup
    summary, sizes = evaluate(evaluator, test, None, ProtocolConfig(replications=2))
    assert "multimodality" not in summary
    assert {
        "fid",
        "r_precision_top1",
        "r_precision_top3",
        "mm_dist",
        "diversity",
        "skating_ratio",
        "penetration_m",
        "jerk_m_s3",
    } <= set(summary)
    assert all(v.repeats == 2 for v in summary.values())
    assert 0.0 <= summary["r_precision_top1"].mean <= summary["r_precision_top3"].mean <= 1.0
    assert sizes.test_motions == 40


def test_generated_row_asks_for_test_lengths_and_measures_multimodality(setup):
    _, evaluator, test = setup
    generator = NoiseGenerator()
    config = ProtocolConfig(replications=1, mm_repeats=3, mm_times=2, batch_size=16)
    summary, sizes = evaluate(
        evaluator, test, lambda t, n, s: generator.generate(t, n, seed=s).features, config
    )
    main_calls = generator.calls[:3]  # 40 captions in batches of 16
    assert [len(c[0]) for c in main_calls] == [16, 16, 8]
    assert sum((c[1] for c in main_calls), []) == [len(motion_view(r.features)) for r in test]
    assert len(generator.calls) == 3 + sizes.mm_repeats  # each repeat one call over mm_texts captions
    assert len({c[2] for c in generator.calls}) == len(generator.calls)  # every call its own seed
    assert summary["multimodality"].mean > 0.0
    # shifted noise is far from the real crops: FID above the Real row's
    real, _ = evaluate(evaluator, test, None, ProtocolConfig(replications=1))
    assert summary["fid"].mean > real["fid"].mean


def test_bench_lists_untrained_rows_and_measures_a_stand_in_generator(setup, tmp_path, monkeypatch):
    root, evaluator, _ = setup
    evaluator.save(tmp_path / "evaluator")
    (tmp_path / "runs" / MAIN_RUN).mkdir(parents=True)
    fake = types.ModuleType("mlct.inference.generate")
    (tmp_path / "runs" / "ct_cpu_vanilla").mkdir()  # a run that has not written its checkpoint yet

    def load_generator(run_dir: Path) -> NoiseGenerator:
        if run_dir.name == "ct_cpu_vanilla":
            raise FileNotFoundError(f"{run_dir}/last.pt is missing")
        return NoiseGenerator()

    fake.load_generator = load_generator
    monkeypatch.setitem(sys.modules, "mlct.inference.generate", fake)
    monkeypatch.setattr("mlct.eval.evaluator.SentenceEmbedder", HashEmbedder)
    config = BenchConfig(
        data=root,
        evaluator=tmp_path / "evaluator",
        runs=tmp_path / "runs",
        models=tmp_path / "no-models",
        out=tmp_path / "bench",
        replications=1,
        timing_repeats=2,
        only=("real", "mlct-nfe2", "omega-4", "vanilla-ct"),
    )
    paths = run_bench(config)
    payload = json.loads((tmp_path / "bench" / "quality.json").read_text())
    rows = {r["key"]: r for r in payload["rows"]}
    assert rows["real"]["status"] == "ok" and rows["real"]["aits"] == {}
    aits = rows["mlct-nfe2"]["aits"]["pytorch_cpu"]
    assert rows["mlct-nfe2"]["status"] == "ok" and aits["repeats"] == 2
    assert aits["denoiser_steps_ms"] == [0.5, 0.5] and aits["text_encoder_ms"] == 1.0
    assert "onnxruntime_cpu" not in rows["mlct-nfe2"]["aits"]  # no export in this checkout
    assert rows["omega-4"]["same_as"] == "mlct-nfe2"  # the same run, NFE and omega: measured once
    assert rows["omega-4"]["metrics"] == rows["mlct-nfe2"]["metrics"]
    assert rows["vanilla-ct"]["status"] == "not trained" and "last.pt" in rows["vanilla-ct"]["reason"]
    assert rows["ld-50"]["status"] == "not measured"
    markdown = (tmp_path / "bench" / "quality.md").read_text()
    assert (
        "not trained" in markdown and "MLCT, NFE 2" in markdown and "denoiser steps [0.50, 0.50]" in markdown
    )
    assert all(p.exists() for p in paths)


def test_protocol_config_rejects_too_few_multimodality_repeats():
    with pytest.raises(ValueError, match="must exceed mm_times"):
        ProtocolConfig(mm_repeats=10, mm_times=10)
