"""Stage 1 training: `mlct train-ae --config ae_cpu` (and `mlct encode`).

A straight script in the nanoGPT manner: load the corpus, build the autoencoder, loop with
AdamW, validate on the val split, checkpoint atomically, resume from last.pt on restart.
Loss (MLCT eq. 9): smooth-L1 on normalised features + lambda_j smooth-L1 on joint positions
from the differentiable features -> joints transform (+ a KL term for the VAE ablation).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from mlct.config import build, load_config, parse_overrides, to_dict
from mlct.data.corpus import (
    group_balance_weights,
    label_filter,
    label_groups,
    load_split,
    load_stats,
    oversampled_weights,
)
from mlct.models.autoencoder import MotionAutoencoder, load_growing_decoder
from mlct.models.reconstruction import collate, decoded_loss, evaluate
from mlct.models.runs import AERunConfig, AETrainConfig, load_autoencoder
from mlct.train.loop import (
    Budget,
    CsvLog,
    NonFiniteLoss,
    add_run_arguments,
    check_finite,
    init_distributed,
    load_checkpoint,
    load_resume_checkpoint,
    plot_curves,
    save_checkpoint,
    shutdown_distributed,
)


def stop_step(cfg: AETrainConfig) -> int:
    """The step a run ends at: max_steps, or stop_at_step when it is set and earlier."""
    return min(cfg.max_steps, cfg.stop_at_step) if cfg.stop_at_step > 0 else cfg.max_steps


class Batcher:
    """Seeded epoch permutations, bucketed by length so that a batch pads little (on CPU the
    transformer's cost follows the longest motion in the batch). Its state (epoch, cursor) is
    part of the checkpoint, so a resumed run sees the same batches. With `weights`, an epoch is
    n draws with replacement from those probabilities instead of a permutation."""

    def __init__(
        self,
        n: int,
        batch: int,
        seed: int,
        rank: int = 0,
        world: int = 1,
        lengths: list[int] | None = None,
        bucket: int = 32,
        weights: np.ndarray | None = None,
    ):
        self.n, self.batch, self.seed, self.rank, self.world = n, batch, seed, rank, world
        self.weights = weights
        self.lengths = np.asarray(lengths) if lengths is not None else None
        self.bucket = bucket
        self.epoch, self.cursor = 0, 0
        self._perm = self._permutation()

    def _permutation(self) -> np.ndarray:
        rng = np.random.default_rng(self.seed + self.epoch)
        perm = rng.permutation(self.n) if self.weights is None else rng.choice(self.n, self.n, p=self.weights)
        if self.lengths is None:
            return perm
        span = self.batch * self.world
        chunk = span * self.bucket
        out = []
        for s in range(0, self.n, chunk):  # sort within chunks, then shuffle the batches
            part = perm[s : s + chunk]
            part = part[np.argsort(self.lengths[part], kind="stable")]
            batches = [part[k : k + span] for k in range(0, len(part), span)]
            out.extend(batches[i] for i in rng.permutation(len(batches)))
        return np.concatenate(out)

    def next(self) -> np.ndarray:
        span = self.batch * self.world
        if self.cursor + span > self.n:
            self.epoch, self.cursor = self.epoch + 1, 0
            self._perm = self._permutation()
        idx = self._perm[self.cursor + self.rank * self.batch : self.cursor + (self.rank + 1) * self.batch]
        self.cursor += span
        return idx

    def state(self) -> dict:
        return {"epoch": self.epoch, "cursor": self.cursor}

    def load(self, st: dict) -> None:
        self.epoch, self.cursor = st["epoch"], st["cursor"]
        self._perm = self._permutation()


def reconstruction_loss(
    model: MotionAutoencoder,
    x: torch.Tensor,
    mask: torch.Tensor,
    mean: torch.Tensor,
    std: torch.Tensor,
    cfg: AETrainConfig,
) -> tuple[torch.Tensor, dict[str, float]]:
    recon, _, extras = model(x, mask)
    loss, parts = decoded_loss(recon, x, mask, mean, std, cfg)
    if "kl" in extras:
        loss = loss + cfg.kl_weight * extras["kl"]
        parts["kl"] = extras["kl"].item()
    return loss, parts


def load_warm_start(path: Path) -> dict:
    """The checkpoint named by train.init_from: a stage-1 run folder (its best.pt, the weights
    its latents come from) or a checkpoint file."""
    ck_path = path / "best.pt" if path.is_dir() else path
    if not ck_path.exists():
        raise FileNotFoundError(
            f"train.init_from: {ck_path} is missing (name a stage-1 run folder or a checkpoint)"
        )
    ck = load_checkpoint(ck_path)
    if "model" not in ck or "ema" in ck:
        raise ValueError(f"train.init_from: {ck_path} is not a stage-1 checkpoint")
    return ck


def lr_at(step: int, cfg: AETrainConfig) -> float:
    if step < cfg.warmup_steps:
        return cfg.lr * (step + 1) / cfg.warmup_steps
    p = min(1.0, (step - cfg.warmup_steps) / max(1, cfg.max_steps - cfg.warmup_steps))
    return cfg.lr * (0.1 + 0.9 * 0.5 * (1 + math.cos(math.pi * p)))


def train(run: AERunConfig, out_dir: Path) -> dict:
    cfg = run.train
    torch.set_num_threads(cfg.threads)
    rank, world = init_distributed(cfg.ddp)
    out_dir.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(cfg.seed + rank)
    mean, std = load_stats(run.data)
    train_recs = load_split(run.data, "train")
    val_recs = load_split(run.data, "val")
    mcfg = run.model
    if mcfg.feature_dim != mean.shape[0]:
        raise ValueError(
            f"config feature_dim {mcfg.feature_dim} but corpus {run.data} has {mean.shape[0]}-d "
            "features: set model.feature_dim (263 HumanML3D, 251 KIT-ML)"
        )
    model = MotionAutoencoder(mcfg)
    if cfg.freeze_encoder:
        model.encoder.requires_grad_(False)
    if cfg.freeze_decoder:
        model.decoder.requires_grad_(False)
    trained = [p for p in model.parameters() if p.requires_grad]
    opt = torch.optim.AdamW(trained, lr=cfg.lr, weight_decay=cfg.weight_decay)
    weights = None
    if cfg.balance > 0:
        group = label_groups(run.data, [r.name for r in train_recs], cfg.balance_by, "set train.balance: 0")
        weights = group_balance_weights(group, cfg.balance)
        if rank == 0:
            print(
                f"train-ae: balanced sampling by {cfg.balance_by} (power {cfg.balance}): the rarest "
                f"{cfg.balance_by} is drawn {weights.max() / weights.min():.1f}x as often per motion"
            )
    if cfg.oversample:
        chosen = label_filter(run.data, [r.name for r in train_recs], cfg.oversample)
        before = float(chosen.mean()) if weights is None else float(weights[chosen].sum())
        weights = oversampled_weights(weights, chosen, cfg.oversample_share)
        if rank == 0:
            print(
                f"train-ae: {int(chosen.sum())} motions match {list(cfg.oversample)}; they get "
                f"{cfg.oversample_share:.0%} of the draws (were {before:.1%})"
            )
    lengths = [r.length for r in train_recs]
    batcher = Batcher(len(train_recs), cfg.batch_size, cfg.seed, rank, world, lengths, weights=weights)
    step, best, elapsed = 0, math.inf, 0.0
    last = out_dir / "last.pt"
    ck = load_resume_checkpoint(last, to_dict(run), lambda c: to_dict(build(AERunConfig, c)))
    if ck is not None:
        model.load_state_dict(ck["model"])
        opt.load_state_dict(ck["optimizer"])
        batcher.load(ck["batcher"])
        torch.set_rng_state(ck["torch_rng"])
        step, best, elapsed = ck["step"], ck["best"], ck["elapsed_s"]
        if rank == 0:
            print(f"resuming from {last} at step {step}")
    elif cfg.init_from:
        warm = load_warm_start(Path(cfg.init_from))
        try:
            grown = load_growing_decoder(model, warm["model"])
        except RuntimeError as e:
            raise ValueError(
                f"train.init_from {cfg.init_from}: its weights do not fit this run's model config ({e})"
            ) from None
        if rank == 0:
            print(f"warm start from {cfg.init_from} (its step {warm['step']}); fresh optimizer, step 0")
            if grown:
                print(f"train-ae: decoder grown by {len(grown)} layers (identity at the start)")
    ddp_model = model
    if world > 1 or cfg.ddp:
        ddp_model = torch.nn.parallel.DistributedDataParallel(model)
    (out_dir / "config.json").write_text(json.dumps(to_dict(run), indent=2))
    log = CsvLog(
        out_dir / "log.csv",
        [
            "step",
            "lr",
            "loss",
            "feature",
            "joint",
            "kl",
            "val_mpjpe_mm",
            "val_mpjpe_global_mm",
            "val_feature_l1",
            "elapsed_s",
        ],
        step,
    )
    budget = Budget(cfg.max_minutes, elapsed)
    mt, st = torch.from_numpy(mean), torch.from_numpy(std)

    def checkpoint() -> None:
        if rank == 0:
            save_checkpoint(
                last,
                {
                    "model": model.state_dict(),
                    "optimizer": opt.state_dict(),
                    "step": step,
                    "batcher": batcher.state(),
                    "torch_rng": torch.get_rng_state(),
                    "best": best,
                    "elapsed_s": budget.elapsed,
                    "config": to_dict(run),
                },
            )

    def validate(best: float) -> float:
        """Validate, log, and keep best.pt (model selection on the val split only)."""
        ev = evaluate(model, val_recs, mean, std)
        log.write(step=step, val_mpjpe_mm=ev["mpjpe_mm"], val_mpjpe_global_mm=ev["mpjpe_global_mm"],
                  val_feature_l1=ev["feature_l1"], elapsed_s=round(budget.elapsed, 1))
        tqdm.write(f"step {step}: val MPJPE {ev['mpjpe_mm']:.1f} mm (global {ev['mpjpe_global_mm']:.1f}),"
                   f" feature L1 {ev['feature_l1']:.4f}, saturated {ev['saturated_share']:.4f}")
        if ev["mpjpe_mm"] < best:
            best = ev["mpjpe_mm"]
            save_checkpoint(out_dir / "best.pt", {"model": model.state_dict(), "step": step,
                                                  "config": to_dict(run), "val": ev})
        return best

    bar = tqdm(total=stop_step(cfg), initial=step, desc=f"train-ae {run.name}", unit="step", disable=rank > 0)
    model.train()
    try:
        while step < stop_step(cfg) and not budget.exhausted():
            for g in opt.param_groups:
                g["lr"] = lr_at(step, cfg)
            if cfg.freeze_encoder:  # evaluation mode (no dropout): its latents stay the warm start's
                model.encoder.eval()
            if cfg.freeze_decoder:  # the decoder stays the one the encoder is fitted to
                model.decoder.eval()
            x, mask = collate(train_recs, batcher.next(), mean, std, mcfg.downsample)
            loss, parts = reconstruction_loss(ddp_model, x, mask, mt, st, cfg)
            check_finite(loss, step)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), cfg.grad_clip)
            opt.step()
            step += 1
            bar.update(1)
            if step % cfg.log_every == 0 and rank == 0:
                bar.set_postfix(loss=f"{loss.item():.4f}")
                log.write(
                    step=step,
                    lr=lr_at(step, cfg),
                    loss=loss.item(),
                    elapsed_s=round(budget.elapsed, 1),
                    **parts,
                )
            if (step % cfg.eval_every == 0 or step == stop_step(cfg)) and rank == 0:
                best = validate(best)
            if step % cfg.ckpt_every == 0:
                checkpoint()
    except NonFiniteLoss as e:
        bar.close()
        print(f"train-ae: {e}")
        raise SystemExit(3) from None
    bar.close()
    checkpoint()
    evaluated_last = step % cfg.eval_every == 0 or step == stop_step(cfg)
    if rank == 0 and (not evaluated_last or not (out_dir / "best.pt").exists()):
        best = validate(best)  # stopped by the time budget between evaluations: the final weights too
        checkpoint()
    if rank == 0:
        plot_curves(
            out_dir / "log.csv",
            out_dir / "loss.png",
            ["loss", "feature", "val_feature_l1"],
            f"autoencoder {run.name}",
        )
        summary = {
            "name": run.name,
            "steps": step,
            "train_seconds": round(budget.elapsed, 1),
            "best_val_mpjpe_mm": best,
        }
        (out_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    shutdown_distributed()
    return {"step": step, "best": best}


@torch.no_grad()
def encode_corpus(run_dir: Path, data: str | None, out: Path) -> dict:
    """Latents of every motion of every split (the encoder is frozen from here on)."""
    model, run = load_autoencoder(run_dir)
    data = data or run.data
    mean, std = load_stats(data)
    ids, splits, lengths, latents, captions = [], [], [], [], []
    for split in ("train", "val", "test"):
        recs = load_split(data, split)
        for s in tqdm(range(0, len(recs), 128), desc=f"encode {split}", unit="batch"):
            idx = np.arange(s, min(s + 128, len(recs)))
            x, mask = collate(recs, idx, mean, std, run.model.downsample)
            z, _ = model.encode(x, mask)
            latents.append(z.numpy())
            for i in idx:
                ids.append(recs[i].name)
                splits.append(split)
                lengths.append(recs[i].length)
                captions.append("\n".join(recs[i].captions))
    arr = np.concatenate(latents).astype(np.float32)
    np.savez(
        out,
        ids=np.array(ids),
        splits=np.array(splits),
        lengths=np.array(lengths),
        latents=arr,
        captions=np.array(captions),
        kind=run.model.kind,
        levels=run.model.levels,
    )
    return {"motions": len(ids), "shape": list(arr.shape), "min": float(arr.min()), "max": float(arr.max())}


def _cmd_train(args: argparse.Namespace) -> int:
    run = load_config(AERunConfig, args.config, parse_overrides(args.set))
    out = Path(args.out or f"runs/{run.name}")
    t = time.time()
    res = train(run, out)
    print(
        f"train-ae: {res['step']} steps in {time.time() - t:.0f} s in this run; best val MPJPE "
        f"{res['best']:.1f} mm; checkpoints in {out}"
    )
    return 0


def _cmd_encode(args: argparse.Namespace) -> int:
    run_dir = Path(args.run)
    if args.refine_steps:
        from mlct.train.refine import RefineConfig, refine_corpus

        out = Path(args.out or run_dir / "latents_refined.npz")
        refine = RefineConfig(steps=args.refine_steps, lr=args.refine_lr)
        res = refine_corpus(run_dir, args.data, out, refine)
        print(f"encode: {res['motions']} motions refined through the decoder -> {out}; stage-1 loss "
              f"{res['loss_before']:.4f} (the encoder's) -> {res['loss_after']:.4f}")
        return 0
    out = Path(args.out or run_dir / "latents.npz")
    res = encode_corpus(run_dir, args.data, out)
    print(
        f"encode: {res['motions']} motions -> {out} latents {res['shape']} in [{res['min']:.3f}, {res['max']:.3f}]"  # noqa: E501
    )
    return 0


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("train-ae", help="stage 1: train the motion autoencoder (resumes from OUT/last.pt)")
    add_run_arguments(p, "ae_cpu")
    p.set_defaults(func=_cmd_train)
    p = sub.add_parser("encode", help="write the quantized latents of every clip (for stage 2)")
    p.add_argument("--run", required=True, help="autoencoder run folder")
    p.add_argument("--data", help="corpus (default: the run's)")
    p.add_argument("--out", help="default RUN/latents.npz (RUN/latents_refined.npz with --refine-steps)")
    p.add_argument("--refine-steps", type=int, default=0,
                   help="refine each latent through the frozen decoder for N steps (mlct.train.refine)")
    p.add_argument("--refine-lr", type=float, default=0.03, help="the refinement's Adam step size")
    p.set_defaults(func=_cmd_encode)
