"""Choosing each (action, style) pair's anchor by what the denoiser does with it.

An embedding the denoiser was trained on is not always one it answers with its own action: the
prototype of `walk-left` is generated as `walk-turn-left`, the medoid caption of `guide` as another
gesture (docs/TEXT.md). So each pair's anchor is picked among candidates, from the one that keeps
most of the pair's own wording to the action's prototype (the same for every style):

    the pair's typical training caption, its prototype, then halfway and a quarter of the way from
    the action's prototype towards the pair's prototype, then the action's prototype.

Each candidate is generated with `seeds` seeds (from SEED0, away from the benchmarks' 0-4) at the
action's typical length and recognised by the majority of its k nearest real training motions in
the evaluator's motion space (`knn_labels`); the style is recognised the same way among the action's
own training motions. The anchor is the candidate with the most motions recognised as the pair's style among
those whose action share is within `tolerance` of the best candidate's, earlier candidates first
on ties. Nothing here sees a prompt set.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from tqdm import tqdm

from mlct.inference.understanding import LabelTable, unit

SEED0 = 1000
TOLERANCE = 0.125  # one motion of 8
CANDIDATES = ("typical caption", "style 1", "style 0.5", "style 0.25", "action prototype")
WEIGHTS = {"style 1": 1.0, "style 0.5": 0.5, "style 0.25": 0.25, "action prototype": 0.0}


@dataclass(frozen=True)
class Choice:
    candidate: str
    action_share: float
    style_share: float
    shares: dict[str, tuple[float, float]]  # every candidate's (action, style) share


def knn_labels(query: np.ndarray, bank: np.ndarray, labels: np.ndarray, k: int) -> np.ndarray:
    """Majority label of the k nearest rows of `bank` (cosine) for every row of `query`; ties go
    to the nearest neighbour's label."""
    q = query / np.linalg.norm(query, axis=1, keepdims=True)
    b = bank / np.linalg.norm(bank, axis=1, keepdims=True)
    near = np.argsort(-(q @ b.T), axis=1)[:, :k]
    out = []
    for row in near:
        votes = Counter(labels[row].tolist())
        best = max(votes.values())
        out.append(next(labels[j] for j in row if votes[labels[j]] == best))
    return np.array(out)


def candidates(table: LabelTable, g: int, typical: np.ndarray) -> dict[str, np.ndarray]:
    action, _ = table.groups[g]
    base = table.action_prototypes[table.actions.index(action)].astype(np.float64)
    proto = table.group_prototypes[g].astype(np.float64)
    out = {"typical caption": np.asarray(typical, np.float64)}
    for name, w in WEIGHTS.items():
        out[name] = unit(base + w * (proto - base))
    return out


def choose(shares: dict[str, tuple[float, float]], tolerance: float) -> str:
    best = max(a for a, _ in shares.values())
    eligible = [c for c in CANDIDATES if c in shares and shares[c][0] >= best - tolerance - 1e-9]
    return max(eligible, key=lambda c: (shares[c][1], -eligible.index(c)))


def calibrate(
    table: LabelTable,
    typical_embeddings: np.ndarray,  # (G, D): each pair's typical caption's embedding
    models_dir: Path,
    data: Path,
    evaluator: Path,
    seeds: int = 8,
    tolerance: float = TOLERANCE,
    threads: int = 2,
    nfe: int | None = None,
    omega: float | None = None,
    k: int = 5,
) -> tuple[LabelTable, list[Choice]]:
    from mlct.data.features import joints_to_features
    from mlct.eval.prompts_bench import build_recogniser, load_corpus
    from mlct.inference.onnx_pipeline import OnnxPipeline

    pipeline = OnnxPipeline(models_dir, threads=threads)
    nfe = int(nfe or pipeline.controls["nfe"]["default"])
    omega = float(pipeline.controls["omega"]["default"] if omega is None else omega)
    corpus = load_corpus(data)
    recognise = build_recogniser(evaluator, corpus, k)
    styles = np.array([corpus.style_of.get(r.name, "normal") for r in corpus.train])
    actions = recognise.bank_labels
    anchors, choices = [], []
    for g in tqdm(range(len(table.groups)), desc="anchors", unit="pair"):
        action, style = table.groups[g]
        seconds = corpus.typical_seconds(action, pipeline.fps)
        own = actions == action
        shares = {}
        vectors = candidates(table, g, typical_embeddings[g])
        for name, vec in vectors.items():
            emb = vec.astype(np.float32)[None]
            feats = [
                joints_to_features(pipeline.generate_from_embedding(emb, nfe, omega, seconds, SEED0 + s))
                for s in range(seeds)
            ]
            motion = recognise.evaluator.embed_motions(feats)
            got = knn_labels(motion, recognise.bank, actions, k)
            got_style = knn_labels(motion, recognise.bank[own], styles[own], k)
            shares[name] = (float(np.mean(got == action)), float(np.mean(got_style == style)))
        pick = choose(shares, tolerance)
        anchors.append(vectors[pick])
        choices.append(Choice(pick, shares[pick][0], shares[pick][1], shares))
    return replace(table, anchors=np.stack(anchors).astype(np.float32)), choices


def calibration_entry(choices: list[Choice], seeds: int, tolerance: float, evaluator_sha: str) -> dict:
    """manifest["understanding"]["calibration"]: how each anchor was chosen (read by people only)."""
    return {
        "seeds": seeds,
        "first_seed": SEED0,
        "tolerance": tolerance,
        "evaluator_sha256": evaluator_sha,
        "candidates": list(CANDIDATES),
        "chosen": [c.candidate for c in choices],
        "action_share": [round(c.action_share, 3) for c in choices],
        "style_share": [round(c.style_share, 3) for c in choices],
    }
