"""Stage 2's captions beyond the corpus' own: the caption grammar's sentences for every training
motion's (action, style), and augmentation in embedding space.

Why: the denoiser answers an embedding it never saw with a plausible but often different motion
(docs/TEXT.md: 0.687 of typed prompts performed from their own embedding, 0.813 from the nearest
action's prototype). Two remedies the text issue names, each a switch of train-ct:
- `train.grammar_captions`: a pool of that many grammar captions per (action, style)
  (python/mlct/data/grammar.py), drawn with probability `train.grammar_share` instead of one of the
  motion's corpus captions, so the denoiser sees far more wordings of each label;
- `train.emb_mix` / `train.emb_noise`: the drawn embedding mixed with another caption of the same
  motion (a random convex combination) and perturbed by Gaussian noise, then put back on the unit
  sphere where MiniLM's embeddings live, so the neighbourhood of every caption maps to its motion.
Both are off by default, and then no random number is drawn: older runs resume bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mlct.data.corpus import read_labels
from mlct.models.text import TextEncoder, cached_embeddings


@dataclass
class GrammarPool:
    """Per training motion, rows into `embeddings` of its (action, style)'s grammar captions."""

    index: list[np.ndarray]
    captions: list[str]
    embeddings: np.ndarray  # (G, 384)
    pairs: int  # (action, style) pairs with a pool


def grammar_pool(
    data_dir: Path,
    ids: list[str],
    count: int,
    cache_dir: Path,
    grammar_file: str = "",
    seed: int = 0,
    encoder: TextEncoder | None = None,
) -> GrammarPool:
    """`count` grammar captions for every (action, style) among `ids` (labels.json), embedded once."""
    from mlct.data.grammar import captions as grammar_captions
    from mlct.data.grammar import load_grammar

    actions, styles = read_labels(data_dir, "action"), read_labels(data_dir, "style")
    if actions is None or styles is None:
        raise FileNotFoundError(
            f"train.grammar_captions needs {Path(data_dir) / 'labels.json'} (from `mlct prepare-data`); "
            "a corpus without action and style labels (HumanML3D, KIT) has its own captions: set it to 0"
        )
    grammar = load_grammar(Path(grammar_file) if grammar_file else None)
    pair_of = [(actions.get(i), styles.get(i)) for i in ids]
    missing = [i for i, (a, s) in zip(ids, pair_of, strict=True) if a is None or s is None]
    if missing:
        raise ValueError(f"{len(missing)} motions have no action or style in labels.json, e.g. {missing[0]}")
    pairs = sorted({(str(a), str(s)) for a, s in pair_of})
    captions: list[str] = []
    rows: dict[tuple[str, str], np.ndarray] = {}
    for a, s in pairs:
        texts = grammar_captions(a, s, count, key=f"{a}|{s}", seed=seed, grammar=grammar)
        rows[(a, s)] = np.arange(len(captions), len(captions) + len(texts))
        captions += texts
    emb = cached_embeddings(captions, cache_dir, encoder)
    return GrammarPool([rows[(str(a), str(s))] for a, s in pair_of], captions, emb, len(pairs))


def draw_rows(
    corpus_index: list[np.ndarray],
    motions: np.ndarray,
    rng: np.random.Generator,
    grammar_index: list[np.ndarray] | None = None,
    grammar_offset: int = 0,
    grammar_share: float = 0.0,
) -> np.ndarray:
    """One caption row per drawn motion: one of its corpus captions, or (with probability
    grammar_share, when a pool exists) one of its grammar captions (rows offset by grammar_offset)."""
    if grammar_index is None or grammar_share <= 0:  # the draws of every run before the pool
        return np.array([corpus_index[m][rng.integers(len(corpus_index[m]))] for m in motions])
    use = rng.random(len(motions)) < grammar_share
    out = []
    for m, g in zip(motions, use, strict=True):
        pool = grammar_index[m] if g and len(grammar_index[m]) else None
        out.append(grammar_offset + pool[rng.integers(len(pool))] if pool is not None
                   else corpus_index[m][rng.integers(len(corpus_index[m]))])
    return np.array(out)


def augment_embeddings(
    emb: np.ndarray, partner: np.ndarray, rng: np.random.Generator, mix: float = 0.0, noise: float = 0.0
) -> np.ndarray:
    """(B, D) unit embeddings -> the same, each mixed with probability `mix` with its row of
    `partner` (another caption of the same motion) by a uniform convex weight, then moved by
    N(0, noise^2) per dimension, and normalised back to unit length."""
    if mix <= 0 and noise <= 0:
        return emb
    out = emb.astype(np.float64, copy=True)
    if mix > 0:
        chosen = rng.random(len(emb)) < mix
        lam = rng.random(len(emb))[:, None]
        out = np.where(chosen[:, None], lam * out + (1 - lam) * partner, out)
    if noise > 0:
        out = out + noise * rng.standard_normal(out.shape)
    norm = np.linalg.norm(out, axis=1, keepdims=True)
    return (out / np.maximum(norm, 1e-12)).astype(np.float32)
