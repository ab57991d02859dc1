"""The trained evaluator: motion and text embeddings in one retrieval space, from a checkpoint.

A motion is seen as its first min(T, 196) frames, cut to a whole number of 4-frame movements (the
motion encoder reads T // 4 movements, so this only makes the cut explicit), normalised with the
dataset's Mean.npy / Std.npy stored in the checkpoint.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch

from mlct.data.skeleton import MAX_FRAMES
from mlct.eval.model import FRAMES_PER_MOVEMENT, EvaluatorConfig, RetrievalModel
from mlct.eval.sentence import SentenceEmbedder

CHECKPOINT_NAME = "evaluator.pt"


def motion_view(features: np.ndarray, start: int = 0, length: int | None = None) -> np.ndarray:
    """Frames [start, start + length) cut to whole movements; length defaults to min(T, 196)."""
    length = min(len(features) - start, MAX_FRAMES) if length is None else length
    length -= length % FRAMES_PER_MOVEMENT
    if length < FRAMES_PER_MOVEMENT:
        raise ValueError(f"a motion needs at least {FRAMES_PER_MOVEMENT} frames, got {len(features)}")
    return features[start : start + length]


def pad_batch(motions: Sequence[np.ndarray]) -> tuple[torch.Tensor, torch.Tensor]:
    """Zero-padded (B, T_max, F) float32 tensor and lengths (B,) int64 of normalised motions."""
    lengths = torch.tensor([len(m) for m in motions], dtype=torch.int64)
    batch = torch.zeros(len(motions), int(lengths.max()), motions[0].shape[-1])
    for i, motion in enumerate(motions):
        batch[i, : len(motion)] = torch.from_numpy(np.asarray(motion, dtype=np.float32))
    return batch, lengths


class Evaluator:
    def __init__(self, model: RetrievalModel, mean: np.ndarray, std: np.ndarray,
                 sentences: SentenceEmbedder | None = None) -> None:
        self.model = model.eval()
        self.mean = mean.astype(np.float32)
        self.std = std.astype(np.float32)
        self.sentences = sentences or SentenceEmbedder()

    @property
    def embedding_dim(self) -> int:
        return self.model.config.embedding_dim

    def normalise(self, features: np.ndarray) -> np.ndarray:
        return (features - self.mean) / self.std

    @torch.no_grad()
    def embed_motions(self, features: Sequence[np.ndarray], batch_size: int = 128) -> np.ndarray:
        """(N, D) embeddings of un-normalised (T, F) feature arrays."""
        views = [self.normalise(motion_view(f)) for f in features]
        out = []
        for start in range(0, len(views), batch_size):
            batch, lengths = pad_batch(views[start : start + batch_size])
            out.append(self.model.motion(batch, lengths).numpy())
        return np.concatenate(out) if out else np.zeros((0, self.embedding_dim), np.float32)

    @torch.no_grad()
    def embed_sentence_vectors(self, sentence_vectors: np.ndarray) -> np.ndarray:
        """(N, D) embeddings of (N, 384) frozen sentence embeddings."""
        return self.model.text(torch.from_numpy(np.asarray(sentence_vectors, np.float32))).numpy()

    def embed_texts(self, texts: Sequence[str]) -> np.ndarray:
        return self.embed_sentence_vectors(self.sentences.embed(list(texts)))

    def save(self, run_dir: str | Path, extra: dict | None = None) -> Path:
        path = Path(run_dir) / CHECKPOINT_NAME
        path.parent.mkdir(parents=True, exist_ok=True)
        torch.save(
            {
                "config": asdict(self.model.config),
                "state_dict": self.model.state_dict(),
                "mean": self.mean,
                "std": self.std,
                **(extra or {}),
            },
            path,
        )
        return path


def load_evaluator(run_dir: str | Path, sentences: SentenceEmbedder | None = None) -> Evaluator:
    path = Path(run_dir) / CHECKPOINT_NAME
    if not path.exists():
        raise FileNotFoundError(f"{path} not found: train it with `mlct train-evaluator --out {run_dir}`")
    checkpoint = torch.load(path, map_location="cpu", weights_only=False)
    model = RetrievalModel(EvaluatorConfig(**checkpoint["config"]))
    model.load_state_dict(checkpoint["state_dict"])
    return Evaluator(model, checkpoint["mean"], checkpoint["std"], sentences)
