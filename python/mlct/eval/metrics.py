"""Text-to-motion metrics on evaluator embeddings (pure numpy).

The definitions follow Guo et al. 2022 (the HumanML3D protocol, the paper's appendix E):
FID between Gaussian fits, R-precision in pools of 32, MM-Dist, Diversity and MultiModality,
each repeated and reported as mean +- a 95% confidence interval (1.96 std / sqrt(repeats)).
All embeddings are float arrays shaped (N, D); nothing here knows about models or files.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Guo et al. rank each text against the motions of its batch of 32 (the paper's "32 descriptions").
R_PRECISION_POOL = 32
R_PRECISION_TOP_K = 3
# z for a two-sided 95% interval of a mean (Guo et al. use the same 1.96 * std / sqrt(n)).
Z_95 = 1.96


def pairwise_distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Euclidean distances (Na, Nb) between the rows of a (Na, D) and b (Nb, D)."""
    squared = (a * a).sum(1)[:, None] + (b * b).sum(1)[None, :] - 2.0 * a @ b.T
    # Cancellation can leave tiny negatives on the diagonal of a set with itself.
    return np.sqrt(np.maximum(squared, 0.0))


def gaussian_statistics(embeddings: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean (D,) and unbiased covariance (D, D) of embeddings (N, D)."""
    embeddings = np.asarray(embeddings, dtype=np.float64)
    return embeddings.mean(0), np.cov(embeddings, rowvar=False)


def _sqrtm_psd(matrix: np.ndarray) -> np.ndarray:
    """Square root of a symmetric positive semi-definite matrix by eigendecomposition."""
    values, vectors = np.linalg.eigh(matrix)
    return (vectors * np.sqrt(np.clip(values, 0.0, None))) @ vectors.T


def frechet_distance(mu1: np.ndarray, cov1: np.ndarray, mu2: np.ndarray, cov2: np.ndarray) -> float:
    """||mu1 - mu2||^2 + Tr(C1 + C2 - 2 (C1 C2)^(1/2)) (paper eq. 17).

    Tr((C1 C2)^(1/2)) equals Tr((s C2 s)^(1/2)) with s = C1^(1/2); the second matrix is symmetric
    PSD, so eigh gives a real, stable root where a general sqrtm of C1 C2 can go complex.
    """
    root1 = _sqrtm_psd(cov1)
    trace_cross = np.sqrt(np.clip(np.linalg.eigvalsh(root1 @ cov2 @ root1), 0.0, None)).sum()
    diff = mu1 - mu2
    return float(diff @ diff + np.trace(cov1) + np.trace(cov2) - 2.0 * trace_cross)


def fid(real: np.ndarray, generated: np.ndarray) -> float:
    """FID between two embedding sets (N1, D) and (N2, D)."""
    return frechet_distance(*gaussian_statistics(real), *gaussian_statistics(generated))


def r_precision(text: np.ndarray, motion: np.ndarray, rng: np.random.Generator, pool: int = R_PRECISION_POOL,
                top_k: int = R_PRECISION_TOP_K) -> np.ndarray:
    """Top-1..top_k retrieval accuracy (top_k,) of matched pairs text[i] <-> motion[i].

    The pairs are shuffled and cut into pools of `pool`; in each pool every text ranks the pool's
    motions by distance and counts a hit when its own motion is among the k nearest. A trailing
    partial pool is dropped, as Guo et al.'s loader does with drop_last.
    """
    order = rng.permutation(len(text))
    pools = len(order) // pool
    if pools == 0:
        raise ValueError(f"R-precision needs at least {pool} pairs, got {len(text)}")
    hits = np.zeros(top_k)
    for p in range(pools):
        index = order[p * pool : (p + 1) * pool]
        distances = pairwise_distances(text[index], motion[index])
        # rank of the true motion for each text: how many motions are strictly closer
        rank = (distances < np.diagonal(distances)[:, None]).sum(1)
        hits += [(rank < k).sum() for k in range(1, top_k + 1)]
    return hits / (pools * pool)


def mm_dist(text: np.ndarray, motion: np.ndarray) -> float:
    """Mean distance between matched text and motion embeddings (paper eq. 18)."""
    return float(np.linalg.norm(text - motion, axis=1).mean())


def diversity(embeddings: np.ndarray, times: int, rng: np.random.Generator) -> float:
    """Mean distance between two random, independently drawn subsets of `times` rows (eq. 19)."""
    if len(embeddings) <= times:
        raise ValueError(f"diversity needs more than {times} embeddings, got {len(embeddings)}")
    first = rng.choice(len(embeddings), times, replace=False)
    second = rng.choice(len(embeddings), times, replace=False)
    return float(np.linalg.norm(embeddings[first] - embeddings[second], axis=1).mean())


def multimodality(embeddings: np.ndarray, times: int, rng: np.random.Generator) -> float:
    """Mean distance between generations of the same text (eq. 20).

    embeddings: (J texts, R repeats, D). Two index subsets of size `times` are drawn from the R
    repeats (shared by all texts, as in Guo et al.) and paired off.
    """
    if embeddings.ndim != 3 or embeddings.shape[1] <= times:
        raise ValueError(f"multimodality needs (J, R > {times}, D) embeddings, got {embeddings.shape}")
    first = rng.choice(embeddings.shape[1], times, replace=False)
    second = rng.choice(embeddings.shape[1], times, replace=False)
    return float(np.linalg.norm(embeddings[:, first] - embeddings[:, second], axis=2).mean())


@dataclass(frozen=True)
class Interval:
    """Mean and half-width of its 95% confidence interval over repeats."""

    mean: float
    ci95: float
    repeats: int


def mean_interval(values: np.ndarray | list[float]) -> Interval:
    """Mean +- 1.96 std / sqrt(n) over repeated measurements (population std, as Guo et al.)."""
    values = np.asarray(values, dtype=np.float64)
    return Interval(float(values.mean()), float(Z_95 * values.std() / np.sqrt(len(values))), len(values))
