"""The four exported graphs as torch modules, with the contract's input and output names
(docs/CONTRACT.md). Everything the browser would otherwise have to re-implement lives inside
a graph: pooling and normalisation, the cluster softmax, c_skip/c_out and the clamp, and
de-normalisation plus features -> joints."""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from mlct.models.autoencoder import MotionAutoencoder
from mlct.models.denoiser import LatentDenoiser
from mlct.models.motion_ops import features_to_joints


class ClusterGraph(nn.Module):
    """embedding (B, 384) -> reference (B, n, d) = softmax(scale c K^T) V."""

    def __init__(self, keys: np.ndarray, values: np.ndarray, scale: float):
        super().__init__()
        self.register_buffer("keys", torch.from_numpy(keys.astype(np.float32)))
        self.register_buffer("values", torch.from_numpy(values.astype(np.float32)).flatten(1))
        self.n, self.d = values.shape[1:]
        self.scale = float(scale)

    def forward(self, embedding: torch.Tensor) -> torch.Tensor:
        w = torch.softmax(self.scale * embedding @ self.keys.T, dim=-1)
        return (w @ self.values).reshape(-1, self.n, self.d)


class DenoiserGraph(nn.Module):
    """One consistency step: the clamped estimate S(sample, timestep, embedding, omega, reference)."""

    def __init__(self, model: LatentDenoiser):
        super().__init__()
        self.model = model

    def forward(self, sample: torch.Tensor, timestep: torch.Tensor, embedding: torch.Tensor,
                omega: torch.Tensor, reference: torch.Tensor) -> torch.Tensor:
        ref = reference if self.model.cfg.cluster_guidance else None
        out = self.model(sample, timestep, embedding, omega, ref)
        if not self.model.cfg.cluster_guidance:
            out = out + 0.0 * reference  # keep the input in the graph so the contract holds
        if not self.model.cfg.omega_input:
            out = out + 0.0 * omega[:, None, None]
        return out.clamp(-1.0, 1.0)


class DecoderGraph(nn.Module):
    """latent (B, n, d), length (B,) -> joints (B, max(length), 22, 3) in metres."""

    def __init__(self, ae: MotionAutoencoder, mean: np.ndarray, std: np.ndarray, num_joints: int = 22):
        super().__init__()
        self.ae = ae
        self.register_buffer("mean", torch.from_numpy(mean.astype(np.float32)))
        self.register_buffer("std", torch.from_numpy(std.astype(np.float32)))
        self.num_joints = num_joints

    def forward(self, latent: torch.Tensor, length: torch.Tensor) -> torch.Tensor:
        feats = self.ae.decode(latent, length) * self.std + self.mean  # all max_frames queries
        joints = features_to_joints(feats, self.num_joints)
        frames = torch.arange(length.max(), device=latent.device)  # dynamic: Range in the graph
        return joints.index_select(1, frames)
