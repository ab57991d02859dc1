"""Clustering guidance (MLCT section 4.3): k-means over the training captions' embeddings;
keys = centres, values = mean latent of the motions whose captions fall in each cluster.
At generation the reference I = softmax(scale * c K^T) V is computed once.

The authors use no scaling (scale = 1). With unit-length MiniLM embeddings the dot products
lie in [-1, 1], so softmax over them is nearly uniform and I collapses to the global mean
latent; we therefore default to scale = 20 (a temperature of 0.05) and keep 1 available.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass
class ClusterDictionary:
    keys: np.ndarray  # (K, 384) centres
    values: np.ndarray  # (K, n, d) mean latents
    scale: float
    counts: np.ndarray  # (K,) training (caption, motion) pairs per cluster

    def reference(self, emb: np.ndarray) -> np.ndarray:
        """(B, 384) -> (B, n, d)."""
        logits = self.scale * emb @ self.keys.T
        logits -= logits.max(-1, keepdims=True)
        w = np.exp(logits)
        w /= w.sum(-1, keepdims=True)
        return np.einsum("bk,knd->bnd", w, self.values).astype(np.float32)

    def save(self, path: Path) -> None:
        np.savez(path, keys=self.keys, values=self.values, scale=self.scale, counts=self.counts)

    @classmethod
    def load(cls, path: Path) -> ClusterDictionary:
        if not Path(path).exists():
            raise FileNotFoundError(f"cluster dictionary {path} is missing")
        d = np.load(path)
        return cls(d["keys"], d["values"], float(d["scale"]), d["counts"])


def build_dictionary(
    embeddings: np.ndarray, latents: np.ndarray, k: int, scale: float, seed: int = 0
) -> ClusterDictionary:
    """embeddings (P, 384) and latents (P, n, d) of training (caption, motion) pairs."""
    from sklearn.cluster import KMeans

    k = min(k, len(np.unique(embeddings, axis=0)))
    km = KMeans(n_clusters=k, n_init=3, random_state=seed).fit(embeddings)
    labels = km.labels_
    values = np.zeros((k, *latents.shape[1:]), dtype=np.float32)
    counts = np.bincount(labels, minlength=k)
    for c in range(k):
        values[c] = latents[labels == c].mean(0)
    return ClusterDictionary(km.cluster_centers_.astype(np.float32), values, float(scale), counts)


def balance_weights(
    caption_index: list[np.ndarray],
    embeddings: np.ndarray,
    keys: np.ndarray,
    counts: np.ndarray,
    power: float,
) -> np.ndarray:
    """Sampling probability per motion that flattens the caption clusters: each caption counts
    its cluster's size to the power -`power` (0 = uniform, 1 = every cluster equally often),
    a motion takes the mean over its captions. Rare actions (Bandai's dataset-1 gestures have
    ~15 clips against ~400 for the hand raises) are then seen often enough to be learned; the
    rule needs no labels, so it works unchanged on HumanML3D or KIT captions."""
    nearest = np.argmax(embeddings @ keys.T, axis=1)
    per_caption = np.maximum(counts[nearest], 1).astype(np.float64) ** -power
    w = np.array([per_caption[ix].mean() for ix in caption_index])
    return w / w.sum()
