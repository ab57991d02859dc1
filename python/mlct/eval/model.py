"""Networks of the text-motion retrieval evaluator (networks only: no files, no data, no loss).

Design: Guo et al. 2022's motion side (a "movement encoder" of two strided 1-D convolutions that
turns 4 frames into one movement, then a bidirectional GRU over movements) trained with TMR's
InfoNCE objective (Petrovich et al. 2023) against a frozen sentence embedding.
- Motion side from Guo et al.: it is the encoder the paper's numbers come from, and a GRU over
  T/4 <= 49 steps trains in minutes on a CPU where a transformer over 196 frames would not.
- Loss from TMR instead of Guo's margin loss: InfoNCE uses every in-batch negative, needs no
  pre-trained movement autoencoder stage, and TMR reports better retrieval with it.
- Text side: frozen all-MiniLM-L6-v2 (384-d, the product's own text encoder family) plus a small
  trainable MLP. Guo's word-level GloVe + POS encoder would need vocabularies we do not ship.
Both embeddings are L2-normalised, so Euclidean distances in the metrics are chord distances on the
unit sphere (0..2) and are not on the scale of numbers reported with Guo's evaluator.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn
from torch.nn.utils.rnn import pack_padded_sequence

TEXT_DIM = 384  # all-MiniLM-L6-v2 sentence embedding
FRAMES_PER_MOVEMENT = 4  # two stride-2 convolutions


@dataclass(frozen=True)
class EvaluatorConfig:
    feature_dim: int = 263
    # 128 wide (Guo et al. use 512): an epoch over ~5k motions then costs ~20 s on one CPU thread.
    movement_dim: int = 128
    hidden_dim: int = 128
    # Test splits here hold hundreds of motions, not HumanML3D's 4,384; a 64-d space keeps the FID
    # covariance estimate (D x D from N samples) well conditioned, where Guo's 512-d would be singular.
    embedding_dim: int = 64
    text_hidden_dim: int = 512
    dropout: float = 0.2


class MovementEncoder(nn.Module):
    """(B, T, F) normalised features -> (B, T // 4, movement_dim) movements (Guo et al.)."""

    def __init__(self, config: EvaluatorConfig) -> None:
        super().__init__()
        self.conv1 = nn.Conv1d(config.feature_dim, config.movement_dim, kernel_size=4, stride=2, padding=1)
        self.conv2 = nn.Conv1d(config.movement_dim, config.movement_dim, kernel_size=4, stride=2, padding=1)
        self.dropout = nn.Dropout(config.dropout)
        self.out = nn.Linear(config.movement_dim, config.movement_dim)

    def forward(self, features: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
        x = features.transpose(1, 2)  # (B, F, T)
        x = self.dropout(F.leaky_relu(self.conv1(x), 0.2))  # (B, C, T // 2)
        # Zero what lies past each sequence's end, so padding in a batch changes nothing that the
        # second convolution sees near the end: a motion embeds the same alone or batched.
        valid = torch.arange(x.shape[-1], device=x.device)[None, :] < (lengths // 2)[:, None]
        x = x * valid[:, None, :]
        x = self.dropout(F.leaky_relu(self.conv2(x), 0.2))  # (B, C, T // 4)
        return self.out(x.transpose(1, 2))


class MotionEncoder(nn.Module):
    """(B, T, F) normalised features and lengths (B,) -> (B, D) unit-norm embeddings."""

    def __init__(self, config: EvaluatorConfig) -> None:
        super().__init__()
        self.movements = MovementEncoder(config)
        self.gru = nn.GRU(config.movement_dim, config.hidden_dim, batch_first=True, bidirectional=True)
        self.head = nn.Sequential(
            nn.Linear(2 * config.hidden_dim, config.hidden_dim),
            nn.LayerNorm(config.hidden_dim),
            nn.LeakyReLU(0.2),
            nn.Linear(config.hidden_dim, config.embedding_dim),
        )

    def forward(self, features: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
        movements = self.movements(features, lengths)
        steps = torch.clamp(lengths // FRAMES_PER_MOVEMENT, min=1)
        packed = pack_padded_sequence(movements, steps.cpu(), batch_first=True, enforce_sorted=False)
        _, hidden = self.gru(packed)  # (2, B, H): last state of each direction
        summary = torch.cat([hidden[0], hidden[1]], dim=-1)
        return F.normalize(self.head(summary), dim=-1)


class TextProjector(nn.Module):
    """(B, 384) frozen sentence embeddings -> (B, D) unit-norm embeddings."""

    def __init__(self, config: EvaluatorConfig) -> None:
        super().__init__()
        self.net = nn.Sequential(
            nn.Linear(TEXT_DIM, config.text_hidden_dim),
            nn.GELU(),
            nn.Dropout(config.dropout),
            nn.Linear(config.text_hidden_dim, config.embedding_dim),
        )

    def forward(self, sentence_embeddings: torch.Tensor) -> torch.Tensor:
        return F.normalize(self.net(sentence_embeddings), dim=-1)


class RetrievalModel(nn.Module):
    def __init__(self, config: EvaluatorConfig) -> None:
        super().__init__()
        self.config = config
        self.motion = MotionEncoder(config)
        self.text = TextProjector(config)


def info_nce(text: torch.Tensor, motion: torch.Tensor, sentence_similarity: torch.Tensor, temperature: float,
             filter_threshold: float) -> torch.Tensor:
    """Symmetric InfoNCE over a batch of matched pairs (TMR, eq. 2) with negative filtering.

    text, motion: (B, D) unit-norm. sentence_similarity: (B, B) cosine similarity of the frozen
    sentence embeddings; off-diagonal pairs above filter_threshold describe the same thing (our
    captions come from a few labels, so identical captions are common) and are not negatives.
    """
    logits = text @ motion.T / temperature  # (B, B)
    eye = torch.eye(len(logits), dtype=torch.bool, device=logits.device)
    false_negative = (sentence_similarity > filter_threshold) & ~eye
    logits = logits.masked_fill(false_negative, float("-inf"))
    target = torch.arange(len(logits), device=logits.device)
    return 0.5 * (F.cross_entropy(logits, target) + F.cross_entropy(logits.T, target))
