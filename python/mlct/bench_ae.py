"""`mlct bench-ae`: the autoencoder table (issue: stage 1) on the TEST split.

For every stage-1 run given (default: the cpu configuration and its ablations over the
quantization levels l and the KL-VAE), reports MPJPE in millimetres (root-aligned and global),
feature L1 on normalised features, the share of latent values saturated at +-1, the training
steps and the training time measured when it ran. Writes bench/ae.json and bench/ae.md.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from mlct.data import load_split, load_stats

DEFAULT_RUNS = ["ae_cpu_v2", "ae_cpu", "ae_cpu_l256_short", "ae_cpu_l64", "ae_cpu_l1024", "ae_cpu_kl"]


def bench_autoencoders(runs: list[Path], data: str | None, out_dir: Path) -> list[dict]:
    from mlct.train_ae import evaluate, load_autoencoder

    torch.set_num_threads(1)
    rows = []
    for run_dir in runs:
        if not (run_dir / "best.pt").exists():
            rows.append({"run": run_dir.name, "status": "not trained"})
            continue
        model, run = load_autoencoder(run_dir)
        corpus = data or run.data
        mean, std = load_stats(corpus)
        ev = evaluate(model, load_split(corpus, "test"), mean, std)
        summary = (
            json.loads((run_dir / "summary.json").read_text()) if (run_dir / "summary.json").exists() else {}
        )
        ck = torch.load(run_dir / "best.pt", map_location="cpu", weights_only=False)
        rows.append(
            {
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
                "test_heading_change_err_deg": ev["heading_change_err_deg"],
                "root_weight": run.train.root_weight,
                "saturated_share": None if np.isnan(ev["saturated_share"]) else ev["saturated_share"],
            }
        )
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "ae.json").write_text(json.dumps({"split": "test", "rows": rows}, indent=2) + "\n")
    lines = [
        "# Stage 1: motion autoencoder on the test split",
        "",
        "Produced by `mlct bench-ae`. MPJPE is the mean per-joint position error of the reconstruction, "
        "root-aligned (pelvis subtracted per frame) and global (after integrating the root). Training time "
        "is wall clock on this 2-core machine, one thread, while other work shared it. Turn error: mean "
        "absolute error of each motion's total yaw change (the trajectory's turn), in degrees.",
        "",
        "| run | latent | l | lr | root weight | steps | train time | MPJPE (mm) | global MPJPE (mm) | "
        "turn error (deg) | feature L1 | saturated at ±1 |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if r.get("status"):
            lines.append(f"| {r['run']} | {r['status']} | | | | | | | | | | |")
            continue
        lv = r["levels"] if r["levels"] else "KL-VAE"
        sat = f"{100 * r['saturated_share']:.2f}%" if r["saturated_share"] is not None else "-"
        lines.append(
            f"| {r['run']} | {r['latent']} | {lv} | {r['lr']:g} | {r['root_weight']:g} | {r['steps']} | "
            f"{r['train_seconds'] / 60:.1f} min | "
            f"{r['test_mpjpe_mm']:.1f} | {r['test_mpjpe_global_mm']:.1f} | "
            f"{r['test_heading_change_err_deg']:.1f} | {r['test_feature_l1']:.3f} | {sat} |"
        )
    (out_dir / "ae.md").write_text("\n".join(lines) + "\n")
    return rows


def _cmd(args: argparse.Namespace) -> int:
    runs = [Path(args.runs_dir) / r for r in (args.runs or DEFAULT_RUNS)]
    for r in bench_autoencoders(runs, args.data, Path(args.out)):
        print(r)
    print(f"wrote {Path(args.out) / 'ae.md'}")
    return 0


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench-ae", help="autoencoder reconstruction table on the test split (bench/ae.*)")
    p.add_argument("--runs", nargs="*", help=f"run names under --runs-dir (default {' '.join(DEFAULT_RUNS)})")
    p.add_argument("--runs-dir", default="runs")
    p.add_argument("--data", help="corpus (default: each run's)")
    p.add_argument("--out", default="bench")
    p.set_defaults(func=_cmd)
