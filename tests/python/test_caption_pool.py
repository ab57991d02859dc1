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
