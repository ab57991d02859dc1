"""`mlct bench hard`'s PyTorch rows: a stage-2 run generates through mlct.inference.generate.Generator
as the quality bench calls it, and a row whose run is not here is skipped with one line, never filled in."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from test_autoencoder import _run_config

from mlct.config import build
from mlct.data.corpus import load_split
from mlct.eval.evaluator import motion_view
from mlct.eval.hard_bench import (
    ROWS,
    HardBenchConfig,
    HardRow,
    RunFeatures,
    _generator,
    _motions,
    missing_run,
    run_hard_bench,
    write_hard_markdown,
)
from mlct.inference.generate import Generator
from mlct.models.runs import CTRunConfig

BENCH = Path(__file__).resolve().parents[2] / "bench"
TINY_CT = {"latent_tokens": 2, "latent_dim": 16, "width": 32, "layers": 1, "heads": 2, "ff": 64}


@pytest.fixture(scope="module")
def runs(tiny_corpus, tmp_path_factory) -> Path:
    """A runs folder holding one tiny stage-2 run, `tiny`, on a tiny autoencoder's latents."""
    from mlct.train.ae import encode_corpus
    from mlct.train.ae import train as train_ae
    from mlct.train.ct import train as train_ct

    root = tmp_path_factory.mktemp("runs")
    train_ae(_run_config(tiny_corpus, 2), root / "ae")
    encode_corpus(root / "ae", None, root / "ae" / "latents.npz")
    train = {"batch_size": 4, "max_steps": 2, "warmup_steps": 1, "cluster_k": 2, "eval_every": 1000,
             "ckpt_every": 1000, "log_every": 1, "threads": 1}
    ct = build(CTRunConfig, {"name": "tiny", "ae_run": str(root / "ae"), "model": TINY_CT, "train": train})
    train_ct(ct, root / "tiny")
    return root


def test_a_run_row_generates_through_the_pytorch_generator_as_mlct_bench_does(runs, tiny_corpus):
    import types

    row = HardRow("tiny-row", "tiny", 2, run="tiny")
    config = HardBenchConfig(runs=runs)
    assert missing_run(row, runs) is None
    generate = _generator(row, config, {})
    assert isinstance(generate, RunFeatures) and isinstance(generate.generator, Generator)
    test = load_split(tiny_corpus, "test")
    captions = [rec.captions[0] for rec in test]
    lengths = [len(motion_view(rec.features)) for rec in test]
    rng, seeds = np.random.default_rng(0), np.random.default_rng([0, 0, 1])
    motions = _motions(row, generate, types.SimpleNamespace(test=test), captions, rng, seeds)
    # one batch of the quality bench's (fewer than 64 captions): the seed is the first draw of the stream
    seed = int(np.random.default_rng([0, 0, 1]).integers(2**32))
    expected = Generator(runs / "tiny").generate(captions, lengths, 2, 4.0, seed).features
    assert [m.shape for m in motions] == [(n, 263) for n in lengths]
    for got, want in zip(motions, expected, strict=True):
        np.testing.assert_array_equal(got, want)


def test_a_missing_run_is_one_line_and_nothing_is_written(tmp_path, capsys):
    (row,) = [r for r in ROWS if r.key == "ablation-vanilla-v6"]
    out = tmp_path / "quality_hard"
    config = HardBenchConfig(runs=tmp_path / "runs", only=(row.key,), out=out)
    assert run_hard_bench(config) == []
    note = f"ablation-vanilla-v6: skipped, {tmp_path / 'runs' / row.run} does not exist"
    assert capsys.readouterr().out == note + "\n"
    assert not out.with_suffix(".json").exists() and not out.with_suffix(".md").exists()
    (tmp_path / "runs" / row.run).mkdir(parents=True)  # a folder that training has not written to yet
    assert "has no last.pt" in missing_run(row, tmp_path / "runs")


def test_the_markdown_lists_the_skipped_rows(tmp_path):
    payload = json.loads((BENCH / "quality_hard.json").read_text(encoding="utf-8"))
    note = "ablation-vanilla-v6: skipped, runs/ct_cpu_vanilla_v6 does not exist"
    payload["meta"]["skipped"] = [note]
    text = write_hard_markdown(payload, tmp_path / "q.md").read_text(encoding="utf-8")
    assert f"Skipped (not filled in):\n\n- {note}\n" in text
