"""Stage 2's caption draws and embedding augmentation (mlct.train.caption_pool)."""

from __future__ import annotations

import numpy as np
import pytest

from mlct.models.runs import CTTrainConfig
from mlct.train.caption_pool import augment_embeddings, draw_rows


def _unit(rng: np.random.Generator, n: int, d: int = 16) -> np.ndarray:
    x = rng.standard_normal((n, d))
    return (x / np.linalg.norm(x, axis=1, keepdims=True)).astype(np.float32)


def test_without_a_pool_the_draws_are_the_ones_every_earlier_run_made():
    index = [np.array([0, 1, 2]), np.array([3]), np.array([4, 5])]
    motions = np.array([0, 2, 1, 0, 2, 2])
    a, b = np.random.default_rng(7), np.random.default_rng(7)
    before = np.array([index[m][b.integers(len(index[m]))] for m in motions])  # train-ct's old loop
    np.testing.assert_array_equal(draw_rows(index, motions, a), before)
    assert a.integers(10**9) == b.integers(10**9)  # and the generator is left in the same state


def test_the_pool_is_drawn_at_its_share_and_offset_past_the_corpus_rows():
    index = [np.array([0]), np.array([1])]
    pool = [np.array([0, 1, 2]), np.array([3, 4])]
    motions = np.repeat([0, 1], 2000)
    rows = draw_rows(index, motions, np.random.default_rng(0), pool, 10, 0.25)
    from_pool = rows >= 10
    assert abs(from_pool.mean() - 0.25) < 0.03
    assert set(rows[(motions == 0) & from_pool]) == {10, 11, 12}
    assert set(rows[(motions == 1) & from_pool]) == {13, 14}
    assert set(rows[~from_pool]) == {0, 1}
    np.testing.assert_array_equal(rows[(motions == 1) & ~from_pool], 1)  # a motion keeps its own captions


def test_augmented_embeddings_stay_unit_and_mix_only_between_the_two():
    rng = np.random.default_rng(0)
    emb, partner = _unit(rng, 500), _unit(rng, 500)
    assert augment_embeddings(emb, partner, rng) is emb  # off: untouched, no draw
    mixed = augment_embeddings(emb, partner, np.random.default_rng(1), mix=1.0)
    np.testing.assert_allclose(np.linalg.norm(mixed, axis=1), 1.0, atol=1e-5)
    # every mixed row lies in the plane of its two embeddings
    basis = np.stack([emb, partner], axis=2).astype(np.float64)
    coef = np.linalg.lstsq(basis[0], mixed[0].astype(np.float64), rcond=None)[0]
    np.testing.assert_allclose(basis[0] @ coef, mixed[0], atol=1e-5)
    assert (coef >= -1e-6).all()
    half = augment_embeddings(emb, partner, np.random.default_rng(2), mix=0.5)
    changed = ~np.isclose(half, emb, atol=1e-6).all(axis=1)
    assert 0.4 < changed.mean() < 0.6


def test_noise_moves_an_embedding_by_about_its_scale():
    rng = np.random.default_rng(3)
    emb = _unit(rng, 2000, 384)
    noisy = augment_embeddings(emb, emb, rng, noise=0.02)
    cos = (noisy * emb).sum(1)
    # |noise| ~ 0.02 * sqrt(384) = 0.39: cosine ~ 1 / sqrt(1 + 0.39^2) = 0.93
    assert 0.91 < float(np.median(cos)) < 0.95
    np.testing.assert_allclose(np.linalg.norm(noisy, axis=1), 1.0, atol=1e-5)


def test_bad_switches_are_refused_in_one_line():
    with pytest.raises(ValueError, match="grammar_share lie in"):
        CTTrainConfig(grammar_share=1.5)
    with pytest.raises(ValueError, match="emb_mix must lie in"):
        CTTrainConfig(emb_mix=-0.1)
    with pytest.raises(ValueError, match="emb_noise be >= 0"):
        CTTrainConfig(emb_noise=-1.0)


def _labelled_ae_run(root, with_labels: bool = True):
    """An autoencoder run folder (latents.npz, config.json naming a corpus) for 8 train + 4 val motions."""
    import json

    rng = np.random.default_rng(0)
    n = 12
    ids = [f"m{i}" for i in range(n)]
    pairs = [("wave-right-hand", "exhausted"), ("walk", "normal"), ("bow", "active")]
    np.savez(
        root / "latents.npz",
        ids=np.array(ids),
        splits=np.array(["train"] * 8 + ["val"] * 4),
        lengths=np.full(n, 60),
        latents=np.clip(rng.standard_normal((n, 2, 8)) * 0.5, -1, 1).astype(np.float32),
        captions=np.array([f"a person does motion {i}" for i in range(n)]),
        kind=np.array("quantized"),
        levels=np.array(256),
    )
    data = root / "corpus"
    data.mkdir()
    if with_labels:
        records = [{"id": i, "action": pairs[k % 3][0], "style": pairs[k % 3][1]} for k, i in enumerate(ids)]
        (data / "labels.json").write_text(json.dumps(records))
    (root / "config.json").write_text(json.dumps({"data": str(data)}))
    return root


def test_stage_two_trains_on_grammar_captions_and_resumes_exactly(tmp_path, monkeypatch, capsys):
    import torch
    from conftest import interrupt_training_at

    import mlct.train.ct as T
    from mlct.config import build
    from mlct.models.runs import CTRunConfig, load_checkpoint

    ae = _labelled_ae_run(tmp_path)

    def run(**extra):
        train_cfg = {"batch_size": 8, "lr": 1e-3, "warmup_steps": 2, "max_steps": 12, "cluster_k": 4,
                     "eval_every": 1000, "ckpt_every": 3, "log_every": 3, "threads": 1,
                     "grammar_captions": 5, "grammar_share": 0.5, "emb_mix": 0.5, "emb_noise": 0.02} | extra
        model = {"width": 32, "layers": 2, "heads": 2, "ff": 64}
        return build(CTRunConfig, {"name": "g", "ae_run": str(ae), "model": model, "train": train_cfg})

    undo = interrupt_training_at(monkeypatch, T, 6)
    with pytest.raises(KeyboardInterrupt):
        T.train(run(), tmp_path / "a")
    undo()
    T.train(run(), tmp_path / "a")
    assert "15 grammar captions for 3 (action, style) pairs, drawn 50% of the time" in capsys.readouterr().out
    T.train(run(), tmp_path / "b")
    a, b = load_checkpoint(tmp_path / "a" / "last.pt"), load_checkpoint(tmp_path / "b" / "last.pt")
    for k in a["ema"]:
        torch.testing.assert_close(a["ema"][k], b["ema"][k], atol=1e-6, rtol=1e-5)
    plain = T.train(run(grammar_captions=0, emb_mix=0.0, emb_noise=0.0, max_steps=2), tmp_path / "c")
    assert plain["step"] == 2


def test_grammar_captions_need_labels_and_say_so(tmp_path):
    from mlct.train.caption_pool import grammar_pool

    ae = _labelled_ae_run(tmp_path, with_labels=False)
    with pytest.raises(FileNotFoundError, match="train.grammar_captions needs .*labels.json"):
        grammar_pool(ae / "corpus", ["m0"], 5, tmp_path / "cache")
