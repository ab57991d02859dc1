"""The label table's caption bank: the corpus' distinct training captions, embedded in batches by the
models folder's own text encoder exactly as the pipeline embeds one prompt."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mlct import SHIPPED_MODELS_DIR
from mlct_export.caption_bank import encode_all, shipped_encoder, training_captions


def test_training_captions_are_the_distinct_labelled_train_captions(tiny_corpus: Path):
    from mlct.data.corpus import parse_text_file

    caps = training_captions(tiny_corpus)
    labels = {r["id"]: r for r in json.loads((tiny_corpus / "labels.json").read_text())}
    expected = {}
    for mid in (tiny_corpus / "train.txt").read_text().split():
        for text, _, _ in parse_text_file(tiny_corpus / "texts" / f"{mid}.txt"):
            expected[(text, labels[mid]["action"], labels[mid]["style"])] = None
    assert list(zip(caps.texts, caps.actions, caps.styles, strict=True)) == list(expected)
    assert {"bow", "walk-turn-left", "wave-right-hand"} <= set(caps.actions)


def test_the_batched_encoder_is_the_pipelines_text_embedding_made_unit():
    from mlct.inference.onnx_pipeline import OnnxPipeline

    texts = ["a person waves the right hand", "someone walks slowly to the left like an old man", "bow"]
    bank = encode_all(shipped_encoder(SHIPPED_MODELS_DIR, 1), texts, batch=2)
    pipeline = OnnxPipeline(SHIPPED_MODELS_DIR, threads=1)
    single = np.concatenate([pipeline.embed(t) for t in texts])
    assert bank.shape == (3, single.shape[1]) and bank.dtype == np.float32
    np.testing.assert_allclose(np.linalg.norm(bank, axis=1), 1.0, atol=1e-6)
    expected = single / np.linalg.norm(single, axis=1, keepdims=True)
    np.testing.assert_allclose(bank, expected, atol=2e-5)  # padding in a batch changes float sums only


def test_a_corpus_without_labels_is_one_line_naming_the_fix(tmp_path: Path):
    with pytest.raises(FileNotFoundError, match="labels.json is missing: build the corpus"):
        training_captions(tmp_path)
