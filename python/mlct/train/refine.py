"""`mlct encode --refine-steps N`: every motion's latent refined through the frozen decoder.

Why: stage 2 learns the latents it is given, so its motions are at best their decodings. An
encoder fitted to a frozen decoder (configs/history/ae_cpu_v6_refit_waves.yaml) gives the waves
latents whose decodings the motion recogniser reads as waves about half the time, although the
decoder can draw them (the shipped denoiser's waves are read as waves three times in four). Here
each motion's latent starts from the encoder's and takes N Adam steps on stage 1's own loss
(models.reconstruction.decoded_loss) through the decoder alone, staying on the quantization grid by the same
straight-through quantizer: the latent a perfect encoder would give that decoder.

Resumable: each batch's latents go to OUT.parts/ as it is done, with the settings and the
autoencoder checkpoint's hash in OUT.parts/meta.json; the same command again skips what is done, and
other settings are refused with one line.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from mlct.data.corpus import load_split, load_stats
from mlct.models.autoencoder import MotionAutoencoder, quantize
from mlct.models.reconstruction import collate, decoded_loss
from mlct.models.runs import AETrainConfig, load_autoencoder

SPLITS = ("train", "val", "test")


@dataclass(frozen=True)
class RefineConfig:
    steps: int = 100
    lr: float = 0.03
    batch: int = 64


def refine_batch(
    model: MotionAutoencoder,
    x: torch.Tensor,
    mask: torch.Tensor,
    mean: torch.Tensor,
    std: torch.Tensor,
    cfg: AETrainConfig,
    refine: RefineConfig,
) -> tuple[torch.Tensor, float, float]:
    """(B, n, d) quantized latents of x after refine.steps steps, with the loss before and after."""
    levels, lengths = model.cfg.levels, mask.sum(1)
    with torch.no_grad():
        start = model.encoder(x, mask)  # pre-tanh: the quantizer's own parameter
    u = start.clone().requires_grad_(True)
    opt = torch.optim.Adam([u], lr=refine.lr)

    def loss_of(z: torch.Tensor) -> torch.Tensor:
        return decoded_loss(model.decode(z, lengths, x.shape[1]), x, mask, mean, std, cfg)[0]

    first = last = float("nan")
    for step in range(refine.steps + 1):
        loss = loss_of(quantize(u, levels))
        if step == 0:
            first = loss.item()
        if step == refine.steps:
            last = loss.item()
            break
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():
        return quantize(u, levels), first, last


def _checkpoint_hash(run_dir: Path) -> str:
    return hashlib.sha256((run_dir / "best.pt").read_bytes()).hexdigest()


def _parts_dir(out: Path, meta: dict) -> Path:
    parts = out.with_name(out.name + ".parts")
    parts.mkdir(parents=True, exist_ok=True)
    path = parts / "meta.json"
    if path.exists():
        before = json.loads(path.read_text(encoding="utf-8"))
        if before != meta:
            differ = sorted(k for k in meta if before.get(k) != meta[k])
            raise ValueError(f"{parts} was refined with other settings ({', '.join(differ)}): "
                             "delete it to start over, or give the same settings")
    else:
        path.write_text(json.dumps(meta, indent=2), encoding="utf-8")
    return parts


def refine_corpus(run_dir: Path, data: str | None, out: Path, refine: RefineConfig) -> dict:
    """encode_corpus's file, with every latent refined; resumes from OUT.parts/."""
    if refine.steps < 1:
        raise ValueError(f"--refine-steps must be at least 1, got {refine.steps}")
    torch.manual_seed(0)
    model, run = load_autoencoder(run_dir)
    model.eval()
    for p in model.parameters():
        p.requires_grad_(False)
    data = data or run.data
    mean, std = load_stats(data)
    mt, st = torch.from_numpy(mean), torch.from_numpy(std)
    meta = asdict(refine) | {"checkpoint_sha256": _checkpoint_hash(run_dir), "data": str(data)}
    parts = _parts_dir(out, meta)
    ids, splits, lengths, captions, latents = [], [], [], [], []
    before, after = [], []
    for split in SPLITS:
        recs = load_split(data, split)
        # Batches of similar lengths: padding costs decoder time on every step.
        order = np.argsort([r.length for r in recs], kind="stable")
        z_split = np.zeros((len(recs), model.cfg.latent_tokens, model.cfg.latent_dim), dtype=np.float32)
        batches = range(0, len(recs), refine.batch)
        for b in tqdm(batches, desc=f"refine {split} ({refine.steps} steps)", unit="batch"):
            idx = order[b : b + refine.batch]
            part = parts / f"{split}-{b // refine.batch:05d}.npz"
            if part.exists():
                saved = np.load(part)
                z, l0, l1 = saved["latents"], float(saved["before"]), float(saved["after"])
            else:
                x, mask = collate(recs, idx, mean, std, run.model.downsample)
                zt, l0, l1 = refine_batch(model, x, mask, mt, st, run.train, refine)
                z = zt.numpy().astype(np.float32)
                tmp = part.with_name(part.stem + ".tmp.npz")
                np.savez(tmp, latents=z, before=l0, after=l1)
                os.replace(tmp, part)
            z_split[idx] = z
            before.append(l0)
            after.append(l1)
        latents.append(z_split)
        for r in recs:
            ids.append(r.name)
            splits.append(split)
            lengths.append(r.length)
            captions.append("\n".join(r.captions))
    arr = np.concatenate(latents)
    np.savez(out, ids=np.array(ids), splits=np.array(splits), lengths=np.array(lengths), latents=arr,
             captions=np.array(captions), kind=run.model.kind, levels=run.model.levels,
             refine=json.dumps(meta))
    return {"motions": len(ids), "shape": list(arr.shape), "loss_before": float(np.mean(before)),
            "loss_after": float(np.mean(after))}
