"""bench/evaluator.{json,md}: how well the evaluator itself retrieves real test pairs.

Two rows, each over 20 replications (a fresh caption draw and pool shuffle each time): the real
test pairs, and the same texts against a random permutation of the motions, which measures the
chance level (1/32, 2/32, 3/32 in expectation) rather than assuming it.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch

from mlct.data.corpus import MotionRecord
from mlct.eval import metrics
from mlct.eval.evaluator import CHECKPOINT_NAME, Evaluator
from mlct.eval.report import commit_text, interval_text, markdown_table, provenance, write_bench_files

REPLICATIONS = 20


def retrieval_rows(evaluator: Evaluator, records: list[MotionRecord], seed: int = 0) -> dict[str, dict]:
    motion = evaluator.embed_motions([r.features for r in records])
    runs: dict[str, list[dict]] = {"real pairs": [], "mismatched pairs": []}
    for r in range(REPLICATIONS):
        rng = np.random.default_rng([seed, r])
        text = evaluator.embed_texts([rec.captions[rng.integers(len(rec.captions))] for rec in records])
        shuffled = motion[rng.permutation(len(motion))]
        for name, paired in (("real pairs", motion), ("mismatched pairs", shuffled)):
            top = metrics.r_precision(text, paired, rng)
            runs[name].append({**{f"r_precision_top{k + 1}": top[k] for k in range(3)},
                               "mm_dist": metrics.mm_dist(text, paired)})
    return {
        name: {key: asdict(metrics.mean_interval([v[key] for v in values])) for key in values[0]}
        for name, values in runs.items()
    }


def write_evaluator_report(
    evaluator: Evaluator, test: list[MotionRecord], run_dir: Path, report: Path
) -> list[Path]:
    checkpoint = torch.load(Path(run_dir) / CHECKPOINT_NAME, map_location="cpu", weights_only=False)
    rows = retrieval_rows(evaluator, test)
    payload = {
        "meta": provenance() | {
            "checkpoint": str(Path(run_dir) / CHECKPOINT_NAME),
            "data": checkpoint.get("data"),
            "test_motions": len(test),
            "replications": REPLICATIONS,
            "pool": metrics.R_PRECISION_POOL,
        },
        "model": checkpoint["config"],
        "training": {
            "config": checkpoint["train_config"],
            "best_epoch": checkpoint["best_epoch"],
            "epochs_run": len(checkpoint["history"]),
            "best_val_r_precision": checkpoint["best_val_r_precision"],
            "train_seconds": checkpoint["train_seconds"],
            "history": checkpoint["history"],
        },
        "test_retrieval": rows,
    }
    header = ["pairs", "R-precision top-1", "top-2", "top-3", "MM-Dist"]
    keys = ("r_precision_top1", "r_precision_top2", "r_precision_top3", "mm_dist")
    table = [[name] + [interval_text(v[k]) for k in keys] for name, v in rows.items()]
    training = payload["training"]
    md = "\n".join([
            "# Evaluator: text-motion retrieval on the test split",
            "",
            f"Checkpoint `{payload['meta']['checkpoint']}`, data `{payload['meta']['data']}`, "
            f"{len(test)} test motions, pools of {metrics.R_PRECISION_POOL}, "
            f"{REPLICATIONS} replications (mean ± 95% interval). Commit {commit_text(payload['meta'])}, "
            f"{payload['meta']['created']}.",
            "",
            markdown_table(header, table),
            "",
            f"Training: {training['epochs_run']} epochs run, best epoch {training['best_epoch']} "
            f"(val R-precision top-1/2/3 {np.round(training['best_val_r_precision'], 3).tolist()}), "
            f"{training['train_seconds']:.0f} s on CPU with {training['config']['model']['embedding_dim']}-d "
            "embeddings. Regenerate with `mlct train-evaluator --data data/bandai-hml --out runs/evaluator`.",
            "",
            "Distances are between unit vectors (0..2), so MM-Dist here is not on the scale of numbers",
            "computed with Guo et al.'s HumanML3D evaluator. Many captions are near-paraphrases of the same",
            "action and style labels, so several motions in a pool can fit a text equally well; the "
            "real-pairs",
            "row is the ceiling that generated motions can be compared against.",
            "",
    ])
    return write_bench_files(report, payload, md)


def run_args(args) -> list[Path]:
    """`mlct bench evaluator`: the report of an evaluator already trained (`mlct train-evaluator`
    writes it after training)."""
    from mlct.data.corpus import load_split
    from mlct.eval.evaluator import load_evaluator

    torch.set_num_threads(args.threads)
    evaluator = load_evaluator(args.evaluator)
    return write_evaluator_report(evaluator, load_split(args.data, "test"), args.evaluator, args.out)


def add_arguments(p) -> None:
    p.add_argument("--data", type=Path, default=Path("data/bandai-hml"))
    p.add_argument("--evaluator", type=Path, default=Path("runs/evaluator"))
    p.add_argument("--out", type=Path, default=Path("bench/evaluator"), help="writes <out>.json and <out>.md")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads")
