"""bench/quality.md from the payload that bench/quality.json holds."""

from __future__ import annotations

from pathlib import Path

from mlct.eval.report import commit_text, interval_text, markdown_table

# (key, column, decimals): FID of good rows is ~1e-4 on unit-norm embeddings, jerk is in the tens
METRIC_COLUMNS = [
    ("r_precision_top1", "R@1 ↑", 3),
    ("r_precision_top2", "R@2 ↑", 3),
    ("r_precision_top3", "R@3 ↑", 3),
    ("fid", "FID ↓", 5),
    ("mm_dist", "MM-Dist ↓", 3),
    ("diversity", "Diversity →", 3),
    ("multimodality", "MModality ↑", 3),
    ("skating_ratio", "Skating ↓", 3),
    ("penetration_m", "Penetration m ↓", 4),
    ("jerk_m_s3", "Jerk m/s³", 1),
]


def _aits_text(row: dict, backend: str) -> str:
    aits = row.get("aits", {}).get(backend)
    return "-" if aits is None else f"{aits['total_s']:.4f}"


def _breakdown_lines(rows: list[dict]) -> list[str]:
    lines = []
    for row in rows:
        for backend, aits in row.get("aits", {}).items():
            if aits.get("text_encoder_ms") is None:
                continue
            steps = ", ".join(f"{ms:.2f}" for ms in aits["denoiser_steps_ms"])
            lines.append(
                f"- {row['label']} ({backend}): text encoder {aits['text_encoder_ms']:.2f} ms, "
                f"clustering {aits['cluster_ms']:.2f} ms, denoiser steps [{steps}] ms, "
                f"decoder {aits['decoder_ms']:.2f} ms, total {aits['total_s'] * 1e3:.2f} "
                f"± {aits['total_std_s'] * 1e3:.2f} ms"
            )
    return lines


def write_quality_markdown(payload: dict, path: Path) -> Path:
    meta, rows = payload["meta"], payload["rows"]
    header = ["Row"] + [name for _, name, _ in METRIC_COLUMNS] + ["AITS PyTorch s", "AITS ORT s"]
    table = []
    for row in rows:
        if row.get("status") != "ok":
            status = f"{row.get('status')}: {row.get('reason', '')}"
            table.append([row["label"], status] + [""] * (len(header) - 2))
            continue
        values = [interval_text(row["metrics"].get(key), digits) for key, _, digits in METRIC_COLUMNS]
        aits = (_aits_text(row, backend) for backend in ("pytorch_cpu", "onnxruntime_cpu"))
        table.append([row["label"], *values, *aits])
    sizes = next((row["sizes"] for row in rows if row.get("status") == "ok" and "sizes" in row), None)
    size_text = (f"diversity over {sizes['diversity_times']} pairs; MultiModality over {sizes['mm_texts']} "
                 f"test captions x {sizes['mm_repeats']} generations, {sizes['mm_times']} pairs" if sizes
                 else "no row measured")
    breakdown = _breakdown_lines(rows)
    tt = payload.get("real_train_vs_test_fid")
    sanity = ([f"FID between real train and real test motions (the evaluator's sanity check): "
               f"{interval_text(tt, 5)}.", ""] if tt else [])
    text = "\n".join([
            "# Quality and inference time",
            "",
            f"Test split of `{meta['data']}` ({meta['test_motions']} motions); evaluator "
            f"`{meta['evaluator']}` (see evaluator.md). Each metric: mean ± 95% interval over "
            f"{meta['replications']} replications; R-precision in pools of 32; {size_text}. Physical "
            "measures on joints from the features (skating ratio, mean depth below the floor, mean jerk). "
            "Generated rows use each test motion's length and a random one of its captions.",
            "",
            f"AITS: seconds per sentence at batch 1 for the longest motion ({meta['timing_frames']} frames), "
            f"mean of {meta['timing_repeats']} runs after {meta['timing_warmup']} warm-up runs, "
            f"{meta['threads']} CPU thread(s), {meta['processor']} x{meta['cpu_count']}, 1-minute load "
            f"average {meta['load_average_1m']:.2f} at the start (other work may run beside the "
            "bench, so timings are upper bounds).",
            "",
            f"Written by `mlct bench quality` at commit {commit_text(meta)}, {meta['created']}. Regenerate: "
            "`mlct bench --data data/bandai-hml --evaluator runs/evaluator`.",
            "",
            markdown_table(header, table),
            "",
            *sanity,
            "## AITS per component",
            "",
            *(breakdown or ["No row has a per-component breakdown yet."]),
            "",
    ])
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path
