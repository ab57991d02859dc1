"""`mlct bench ae`: each stage-1 run's reconstruction of the TEST split -> bench/ae.{json,md}: MPJPE
(root-aligned and global), feature L1, latent saturation, turn error, movement kept, training cost."""

from __future__ import annotations

import argparse
import json
import time
from collections import Counter
from pathlib import Path

import numpy as np
import torch

from mlct.data.corpus import load_split, load_stats, read_labels
from mlct.eval.report import write_bench_files

RARE_BELOW = 100  # an action with fewer training motions than this is "rare" (Bandai: dataset-1's)
DEFAULT_RUNS = [
    "ae_cpu_v6_refit", "ae_cpu_v6", "ae_cpu_v5_half", "ae_cpu_v4", "ae_cpu_v3", "ae_cpu_v2", "ae_cpu",
    "ae_cpu_l256_short", "ae_cpu_l64", "ae_cpu_l1024", "ae_cpu_kl",
]


def rare_action_motions(corpus: str | Path, records: list) -> list:
    """The records whose action label has fewer than RARE_BELOW training motions; [] for corpora
    without labels.json (HumanML3D, KIT)."""
    action = read_labels(corpus, "action")
    if action is None:
        return []
    counts = Counter(action.get(r.name) for r in load_split(corpus, "train"))
    return [r for r in records if counts.get(action.get(r.name), 0) < RARE_BELOW]


def bench_autoencoders(runs: list[Path], data: str | None, out_dir: Path) -> list[dict]:
    from mlct.models.reconstruction import evaluate
    from mlct.models.runs import load_autoencoder

    torch.set_num_threads(1)
    rows = []
    splits: dict[str, tuple] = {}
    # runs/ is not committed: a row whose run is not on this machine keeps its earlier measurement
    earlier_path = out_dir / "ae.json"
    earlier = {}
    if earlier_path.exists():
        earlier = {r["run"]: r for r in json.loads(earlier_path.read_text())["rows"]}
    for run_dir in runs:
        if not (run_dir / "best.pt").exists():
            kept = earlier.get(run_dir.name)
            missing = {"run": run_dir.name, "status": "not trained"}
            rows.append(kept if kept and "test_mpjpe_mm" in kept else missing)
            continue
        model, run = load_autoencoder(run_dir)
        corpus = data or run.data
        if corpus not in splits:  # the ablations share a corpus: load its test split once
            test = load_split(corpus, "test")
            splits[corpus] = (load_stats(corpus), test, rare_action_motions(corpus, test))
        (mean, std), test, rare = splits[corpus]
        ev = evaluate(model, test, mean, std)
        ev_rare = evaluate(model, rare, mean, std) if rare else None
        summary_path = run_dir / "summary.json"
        summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
        ck = torch.load(run_dir / "best.pt", map_location="cpu", weights_only=False)
        rows.append({
                "run": run_dir.name,
                "kind": run.model.kind,
                "levels": run.model.levels if run.model.kind == "quantized" else None,
                "latent": f"{run.model.latent_tokens}x{run.model.latent_dim}",
                "lr": run.train.lr,
                "steps": summary.get("steps"),
                "best_step": ck.get("step"),
                "train_seconds": summary.get("train_seconds"),
                "test_mpjpe_mm": ev["mpjpe_mm"],
                "test_mpjpe_global_mm": ev["mpjpe_global_mm"],
                "test_feature_l1": ev["feature_l1"],
                "test_rare_actions": len(rare),
                "test_rare_mpjpe_mm": ev_rare["mpjpe_mm"] if ev_rare else None,
                "test_heading_change_err_deg": ev["heading_change_err_deg"],
                "test_movement_kept": ev["movement_kept"],
                "root_weight": run.train.root_weight,
                "position_weight": run.train.position_weight,
                "balance": run.train.balance,
                "threads": run.train.threads,
                "saturated_share": None if np.isnan(ev["saturated_share"]) else ev["saturated_share"],
                "measured": time.strftime("%Y-%m-%d"),
        })
    lines = [
        "# Stage 1: motion autoencoder on the test split",
        "",
        "Produced by `mlct bench ae`. MPJPE is the mean per-joint position error of the reconstruction, "
        "root-aligned (pelvis subtracted per frame) and global (after integrating the root). Training time "
        "is wall clock on a 2-core CPU on the row's CPU threads, other work running. Turn "
        "error: mean absolute error of each motion's total yaw change (the trajectory's turn), in degrees. "
        "Loss weights: root (the 4 trajectory features) and positions (the root-relative joint positions) "
        "in the feature loss; balance: the power of action-balanced sampling (0 = uniform). Feature L1 "
        "covers all 263 dims, so a position-weighted run trades it (the unused 6D rotations) for MPJPE. "
        f"Rare actions: MPJPE over the test motions whose action has < {RARE_BELOW} training motions "
        "(Bandai's dataset-1 gestures; '-' without labels.json). Movement kept: temporal std of the "
        "root-relative joint positions, reconstruction over original (0 = every motion returned as a "
        "frozen pose, 1 = all its movement).",
        "",
        "| run | latent | l | lr | root / position weight | balance | steps | threads | train time | "
        "MPJPE (mm) | rare actions MPJPE (mm) | global MPJPE (mm) | turn error (deg) | movement kept | "
        "feature L1 | saturated at ±1 |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if r.get("status"):
            lines.append(f"| {r['run']} | {r['status']} |" + " |" * 14)
            continue
        lv = r["levels"] if r["levels"] else "KL-VAE"
        sat = f"{100 * r['saturated_share']:.2f}%" if r["saturated_share"] is not None else "-"
        rare = f"{r['test_rare_mpjpe_mm']:.1f}" if r["test_rare_mpjpe_mm"] is not None else "-"
        lines.append(
            f"| {r['run']} | {r['latent']} | {lv} | {r['lr']:g} | {r['root_weight']:g} / "
            f"{r['position_weight']:g} | {r['balance']:g} | {r['steps']} | {r['threads']} | "
            f"{r['train_seconds'] / 60:.1f} min | "
            f"{r['test_mpjpe_mm']:.1f} | {rare} | {r['test_mpjpe_global_mm']:.1f} | "
            f"{r['test_heading_change_err_deg']:.1f} | {r['test_movement_kept']:.2f} | "
            f"{r['test_feature_l1']:.3f} | {sat} |"
        )
    write_bench_files(out_dir / "ae", {"split": "test", "rows": rows}, "\n".join(lines) + "\n")
    return rows


def run_args(args: argparse.Namespace) -> list[Path]:
    out = Path(args.out)
    bench_autoencoders([Path(args.runs_dir) / r for r in (args.runs or DEFAULT_RUNS)], args.data, out)
    return [out / "ae.json", out / "ae.md"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--runs", nargs="*", help=f"run names under --runs-dir (default {' '.join(DEFAULT_RUNS)})")
    p.add_argument("--runs-dir", default="runs")
    p.add_argument("--data", help="corpus (default: each run's)")
    p.add_argument("--out", default="bench")
