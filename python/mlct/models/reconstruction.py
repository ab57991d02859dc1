"""decode(encode(x)) of corpus motions and its measures (MPJPE, feature L1, latent saturation, turn
error, movement kept): stage 1's validation, `mlct bench ae` and the evaluation's reconstructed rows."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from mlct.data.corpus import MotionRecord
from mlct.models.autoencoder import MotionAutoencoder
from mlct.models.motion_ops import features_to_joints
from mlct.models.runs import AETrainConfig


def collate(
    records: list[MotionRecord], idx: np.ndarray, mean: np.ndarray, std: np.ndarray, multiple: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """(B, T, F) normalised features padded to the batch's longest (rounded up to `multiple`)."""
    lengths = [records[i].length for i in idx]
    t = int(math.ceil(max(lengths) / multiple) * multiple)
    x = np.zeros((len(idx), t, mean.shape[0]), dtype=np.float32)
    mask = np.zeros((len(idx), t), dtype=bool)
    for k, i in enumerate(idx):
        n = lengths[k]
        x[k, :n] = (records[i].features - mean) / std
        mask[k, :n] = True
    return torch.from_numpy(x), torch.from_numpy(mask)


@torch.no_grad()
def decode_latents(
    model: MotionAutoencoder, records: list[MotionRecord], split: str, latents: Path, mean: np.ndarray,
    std: np.ndarray, batch: int = 64,
) -> list[np.ndarray]:
    """decode(z) of each record's latent in a `mlct encode` file (found by id in `split`):
    (T, F) un-normalised features, as reconstruct gives."""
    saved = np.load(latents)
    ids, splits = saved["ids"], saved["splits"]
    where = {str(i): k for k, (i, s) in enumerate(zip(ids, splits, strict=True)) if s == split}
    model.eval()
    out: list[np.ndarray] = []
    for s in range(0, len(records), batch):
        part = records[s : s + batch]
        z = torch.from_numpy(saved["latents"][[where[r.name] for r in part]])
        lengths = torch.tensor([r.length for r in part])
        y = model.decode(z, lengths, int(math.ceil(max(r.length for r in part) / model.cfg.downsample))
                         * model.cfg.downsample).numpy() * std + mean
        out += [y[k, : r.length] for k, r in enumerate(part)]
    return out


@torch.no_grad()
def evaluate(
    model: MotionAutoencoder, records: list[MotionRecord], mean: np.ndarray, std: np.ndarray, batch: int = 64
) -> dict[str, float]:
    """MPJPE (mm; root-aligned and global), feature L1 (normalised), latent saturation, the
    trajectory's turn error, and the share of the pose's movement kept: sum over motions of the
    temporal std of the root-relative joint positions, reconstruction over original (an
    autoencoder that returns a walk as one frozen pose sliding along keeps ~0, an exact one 1)."""
    model.eval()
    nj = 22 if mean.shape[0] == 263 else 21
    mt, st = torch.from_numpy(mean), torch.from_numpy(std)
    err_rel = err_glob = l1 = heading = moved_recon = moved_true = 0.0
    frames = 0
    sat = total = 0
    for s in range(0, len(records), batch):
        idx = np.arange(s, min(s + batch, len(records)))
        x, mask = collate(records, idx, mean, std, model.cfg.downsample)
        z, _ = model.encode(x, mask)
        recon = model.decode(z, mask.sum(1), x.shape[1])
        jp, jt = features_to_joints(recon * st + mt, nj), features_to_joints(x * st + mt, nj)
        m = mask.float()
        d_glob = (jp - jt).norm(dim=-1).mean(-1)
        d_rel = ((jp - jp[..., :1, :]) - (jt - jt[..., :1, :])).norm(dim=-1)[..., 1:].mean(-1)
        err_glob += float((d_glob * m).sum())
        err_rel += float((d_rel * m).sum())
        l1 += float(((recon - x).abs().mean(-1) * m).sum())
        # the trajectory's turn: total yaw change (feature 0 is the half-angle yaw velocity)
        turn_recon = 2 * ((recon[..., 0] * st[0] + mt[0]) * m).sum(1)
        turn_true = 2 * ((x[..., 0] * st[0] + mt[0]) * m).sum(1)
        heading += float((turn_recon - turn_true).abs().sum())
        ric = slice(4, 4 + 3 * (nj - 1))
        moved_recon += float(_temporal_std(recon[..., ric] * st[ric] + mt[ric], m).sum())
        moved_true += float(_temporal_std(x[..., ric] * st[ric] + mt[ric], m).sum())
        frames += int(m.sum())
        if model.cfg.kind == "quantized":
            sat += int((z.abs() >= 1.0).sum())
            total += z.numel()
    model.train()
    return {
        "mpjpe_mm": 1000 * err_rel / frames,
        "mpjpe_global_mm": 1000 * err_glob / frames,
        "feature_l1": l1 / frames,
        "heading_change_err_deg": math.degrees(heading / len(records)),
        "saturated_share": sat / total if total else float("nan"),
        "movement_kept": moved_recon / moved_true if moved_true else float("nan"),
    }


def _temporal_std(v: torch.Tensor, m: torch.Tensor) -> torch.Tensor:
    """(B, T, D) values, (B, T) float mask -> (B,) mean over D of each motion's std over its frames."""
    n = m.sum(1).clamp(min=1)[:, None]
    mu = (v * m[..., None]).sum(1) / n
    var = (((v - mu[:, None]) ** 2) * m[..., None]).sum(1) / n
    return var.sqrt().mean(-1)


@torch.no_grad()
def reconstruct(
    model: MotionAutoencoder, records: list[MotionRecord], mean: np.ndarray, std: np.ndarray, batch: int = 64
) -> list[np.ndarray]:
    """decode(encode(x)) of every record: (T, F) un-normalised features, each at its own length."""
    model.eval()
    out: list[np.ndarray] = []
    for s in range(0, len(records), batch):
        idx = np.arange(s, min(s + batch, len(records)))
        x, mask = collate(records, idx, mean, std, model.cfg.downsample)
        z, _ = model.encode(x, mask)
        y = model.decode(z, mask.sum(1), x.shape[1]).numpy() * std + mean
        out += [y[k, : records[i].length] for k, i in enumerate(idx)]
    return out


def decoded_loss(
    recon: torch.Tensor,
    x: torch.Tensor,
    mask: torch.Tensor,
    mean: torch.Tensor,
    std: torch.Tensor,
    cfg: AETrainConfig,
) -> tuple[torch.Tensor, dict[str, float]]:
    """The reconstruction terms of a decoded batch: weighted smooth-L1 on features + joints."""
    m = mask[..., None].float()
    nj = 22 if x.shape[-1] == 263 else 21
    w = torch.ones(x.shape[-1])
    w[:4] = cfg.root_weight
    w[4 : 4 + 3 * (nj - 1)] = cfg.position_weight
    vel = 4 + 3 * (nj - 1) + 6 * (nj - 1)  # after root, positions and 6D rotations (HumanML3D layout)
    w[vel : vel + 3 * nj] = cfg.velocity_weight
    feat = F.smooth_l1_loss(recon, x, reduction="none", beta=cfg.feature_beta)
    feat = (feat * m * w).sum() / (m.sum() * w.sum())
    j_pred = features_to_joints(recon * std + mean, nj)
    j_true = features_to_joints(x * std + mean, nj)
    joint = (F.smooth_l1_loss(j_pred, j_true, reduction="none") * m[..., None]).sum() / (m.sum() * nj * 3)
    loss = feat + cfg.lambda_joints * joint
    return loss, {"feature": feat.item(), "joint": joint.item()}
