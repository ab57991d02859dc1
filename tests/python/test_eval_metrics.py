"""Behaviour of the text-motion metrics on small sets whose answers are known."""

import numpy as np
import pytest

from mlct.eval import metrics


def test_fid_of_identical_sets_is_zero():
    x = np.random.default_rng(0).normal(size=(200, 8))
    assert metrics.fid(x, x) == pytest.approx(0.0, abs=1e-8)


def test_fid_of_shifted_set_is_squared_shift():
    x = np.random.default_rng(1).normal(size=(300, 4))
    shift = np.array([1.0, 2.0, 0.0, 0.0])
    assert metrics.fid(x, x + shift) == pytest.approx(5.0, rel=1e-9)


def test_frechet_distance_of_known_gaussians():
    # N(0, I) vs N(0, 4 I) in 3-d: Tr(I + 4I - 2 * 2I) = 3
    assert metrics.frechet_distance(np.zeros(3), np.eye(3), np.zeros(3), 4 * np.eye(3)) == pytest.approx(3.0)


def test_r_precision_of_perfect_matcher_is_one():
    x = np.random.default_rng(2).normal(size=(100, 16))
    r = metrics.r_precision(x, x.copy(), np.random.default_rng(0))
    np.testing.assert_allclose(r, [1.0, 1.0, 1.0])


def test_r_precision_counts_second_nearest_for_top_2():
    # each text's own motion is second nearest: a decoy sits closer to every text
    text = np.array([[0.0], [10.0]])
    motion = np.array([[1.0], [9.0]])
    decoyed = np.array([[9.5], [0.5]])  # motion i is farther from text i than motion 1-i is
    assert metrics.r_precision(text, motion, np.random.default_rng(0), pool=2).tolist() == [1, 1, 1]
    assert metrics.r_precision(text, decoyed, np.random.default_rng(0), pool=2).tolist() == [0, 1, 1]


def test_r_precision_drops_partial_pool_and_needs_one_pool():
    x = np.eye(40)
    assert metrics.r_precision(x, x, np.random.default_rng(0)).shape == (3,)
    with pytest.raises(ValueError, match="at least 32"):
        metrics.r_precision(x[:31], x[:31], np.random.default_rng(0))


def test_mm_dist_is_mean_matched_distance():
    text = np.zeros((2, 2))
    motion = np.array([[3.0, 4.0], [0.0, 1.0]])
    assert metrics.mm_dist(text, motion) == pytest.approx(3.0)


def test_diversity_of_constant_set_is_zero():
    assert metrics.diversity(np.ones((50, 6)), 10, np.random.default_rng(0)) == 0.0


def test_diversity_of_two_points_is_bounded_by_their_distance():
    x = np.array([[0.0, 0.0]] * 30 + [[3.0, 4.0]] * 30)
    d = metrics.diversity(x, 20, np.random.default_rng(0))
    assert 0.0 < d < 5.0


def test_multimodality_of_repeated_generations():
    same = np.ones((4, 10, 3))
    assert metrics.multimodality(same, 5, np.random.default_rng(0)) == 0.0
    with pytest.raises(ValueError):
        metrics.multimodality(same, 10, np.random.default_rng(0))


def test_mean_interval_uses_population_std():
    interval = metrics.mean_interval([1.0, 3.0, 1.0, 3.0])
    assert interval.mean == 2.0
    assert interval.ci95 == pytest.approx(1.96 * 1.0 / 2.0)
    assert interval.repeats == 4
