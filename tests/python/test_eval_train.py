"""The evaluator trains on a tiny HumanML3D-layout fixture and embeds into the stated shapes."""

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from mlct.data.corpus import load_split, load_stats
from mlct.eval.evaluator import Evaluator, load_evaluator, motion_view
from mlct.eval.evaluator_report import write_evaluator_report
from mlct.eval.model import EvaluatorConfig, RetrievalModel
from mlct.eval.sentence import SentenceEmbedder
from mlct.eval.train import TrainConfig, checkpoint_extra, random_crop, train_evaluator

torch.set_num_threads(1)
CAPTIONS = ["a person walks forward", "someone runs fast", "a person waves the right hand", "a bow"]


class HashEmbedder(SentenceEmbedder):
    """Deterministic unit vectors per text: the real model costs seconds to load."""

    def _load(self) -> None:
        self._model = "hash"

    def _encode(self, texts: list[str]) -> np.ndarray:
        out = []
        for text in texts:
            seed = int.from_bytes(hashlib.sha256(text.encode()).digest()[:4], "little")
            v = np.random.default_rng(seed).normal(size=384)
            out.append(v / np.linalg.norm(v))
        return np.array(out, dtype=np.float32)


def write_fixture(root: Path, train: int = 16, val: int = 4, test: int = 4, seed: int = 0) -> Path:
    """HumanML3D layout with random, well-formed motions (T in 20..60; joints T + 1 frames) and captions."""
    rng = np.random.default_rng(seed)
    for folder in ("new_joint_vecs", "new_joints", "texts"):
        (root / folder).mkdir(parents=True)
    names = [f"clip{i:03d}" for i in range(train + val + test)]
    for i, name in enumerate(names):
        frames = int(rng.integers(20, 61))
        np.save(root / "new_joint_vecs" / f"{name}.npy", rng.normal(size=(frames, 263)).astype(np.float32))
        np.save(root / "new_joints" / f"{name}.npy", rng.normal(size=(frames + 1, 22, 3)).astype(np.float32))
        lines = [f"{CAPTIONS[i % 4]}#a/DET#0.0#0.0", f"{CAPTIONS[(i + 1) % 4]} slowly#x#0.0#0.0"]
        (root / "texts" / f"{name}.txt").write_text("\n".join(lines) + "\n")
    np.save(root / "Mean.npy", np.zeros(263, np.float32))
    np.save(root / "Std.npy", np.ones(263, np.float32))
    (root / "train.txt").write_text("\n".join(names[:train]))
    (root / "val.txt").write_text("\n".join(names[train : train + val]))
    (root / "test.txt").write_text("\n".join(names[train + val :] + ["missing_clip"]))
    return root


@pytest.fixture
def fixture_root(tmp_path: Path) -> Path:
    return write_fixture(tmp_path / "hml")


def test_motion_view_and_crop_keep_whole_movements():
    features = np.zeros((250, 263), np.float32)
    assert len(motion_view(features)) == 196
    assert len(motion_view(features[:23])) == 20
    rng = np.random.default_rng(0)
    lengths = {len(random_crop(features[:23], rng)) for _ in range(50)}
    assert lengths == {16, 20}


def test_motion_embedding_does_not_depend_on_batch_padding():
    torch.manual_seed(0)
    evaluator = Evaluator(RetrievalModel(EvaluatorConfig()), np.zeros(263), np.ones(263), HashEmbedder())
    rng = np.random.default_rng(0)
    short, long = rng.normal(size=(21, 263)), rng.normal(size=(90, 263))
    together = evaluator.embed_motions([short, long])
    alone = evaluator.embed_motions([short])
    np.testing.assert_allclose(together[0], alone[0], atol=1e-5)


def test_evaluator_trains_and_embeds(fixture_root: Path, tmp_path: Path):
    mean, std = load_stats(fixture_root)
    config = TrainConfig(epochs=2, batch_size=8, model=EvaluatorConfig(movement_dim=32, hidden_dim=32))
    result = train_evaluator(
        load_split(fixture_root, "train"), load_split(fixture_root, "val"), mean, std, config, HashEmbedder()
    )
    assert len(result.history) == 2
    assert all(np.isfinite(h["train_loss"]) for h in result.history)
    assert 0 <= result.best_epoch < 2

    result.evaluator.save(tmp_path / "run")
    evaluator = load_evaluator(tmp_path / "run", HashEmbedder())
    test = load_split(fixture_root, "test")
    motion = evaluator.embed_motions([r.features for r in test])
    text = evaluator.embed_texts([r.captions[0] for r in test])
    assert motion.shape == text.shape == (4, 64)
    np.testing.assert_allclose(np.linalg.norm(motion, axis=1), 1.0, atol=1e-5)
    np.testing.assert_allclose(result.evaluator.embed_motions([test[0].features]), motion[:1], atol=1e-6)


def test_load_evaluator_says_how_to_train(tmp_path: Path):
    with pytest.raises(FileNotFoundError, match="train-evaluator"):
        load_evaluator(tmp_path)


def test_sentence_embedder_is_unit_norm_and_semantic():
    embedder = SentenceEmbedder()
    vectors = embedder.embed(
        ["a person walks forward", "someone is walking ahead", "a man raises both hands"]
    )
    assert vectors.shape == (3, 384)
    np.testing.assert_allclose(np.linalg.norm(vectors, axis=1), 1.0, atol=1e-5)
    assert vectors[0] @ vectors[1] > vectors[0] @ vectors[2]


def test_evaluator_report_measures_real_and_mismatched_pairs(tmp_path: Path):
    root = write_fixture(tmp_path / "hml", train=8, val=4, test=40)
    mean, std = load_stats(root)
    config = TrainConfig(epochs=1, batch_size=8, model=EvaluatorConfig(movement_dim=16, hidden_dim=16))
    train, val, test = (load_split(root, split) for split in ("train", "val", "test"))
    result = train_evaluator(train, val, mean, std, config, HashEmbedder())
    result.evaluator.save(tmp_path / "run", extra=checkpoint_extra(result, config))
    paths = write_evaluator_report(result.evaluator, test, tmp_path / "run", tmp_path / "ev")
    payload = json.loads(paths[0].read_text())
    assert set(payload["test_retrieval"]) == {"real pairs", "mismatched pairs"}
    top1 = payload["test_retrieval"]["mismatched pairs"]["r_precision_top1"]
    assert top1["repeats"] == 20 and 0.0 <= top1["mean"] <= 1.0
    assert payload["training"]["epochs_run"] == 1
    assert "real pairs" in paths[1].read_text()
