"""`mlct bench quality`: every row of rows.py through the protocol, with its AITS -> bench/quality.*.

A row is measured only when its run directory exists and mlct.inference.generate can load it; otherwise it
is written as "not trained" (or "not available" when the generation code is not in this checkout)
with the reason, and without numbers. Rows left out with --only keep their previous entry from
bench/quality.json, each row carrying the date and commit of its own measurement.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from mlct.data.corpus import load_split
from mlct.data.skeleton import MAX_FRAMES
from mlct.eval import metrics
from mlct.eval.aits import time_onnx, time_pytorch
from mlct.eval.evaluator import load_evaluator
from mlct.eval.protocol import ProtocolConfig, evaluate
from mlct.eval.quality_report import write_quality_markdown
from mlct.eval.report import provenance, write_json
from mlct.eval.rows import BenchRow, default_rows
from mlct.eval.train import random_crop

TIMING_WARMUP = 3


@dataclass(frozen=True)
class BenchConfig:
    data: Path = Path("data/bandai-hml")
    evaluator: Path = Path("runs/evaluator")
    runs: Path = Path("runs")  # the folder holding each row's run directory
    models: Path = Path("public/models")  # the exported ONNX models
    out: Path = Path("bench")
    replications: int = 20  # as Guo et al. and the paper
    mm_repeats: int = ProtocolConfig.mm_repeats
    timing_repeats: int = 20  # timed generations per AITS (after warm-up)
    threads: int = 1
    only: tuple[str, ...] = ()  # row keys to run (default: all)
    # run name (rows.py) -> directory, for runs not stored as <runs>/<name>
    run_dirs: tuple[tuple[str, Path], ...] = ()

    def run_dir(self, name: str) -> Path:
        return dict(self.run_dirs).get(name, self.runs / name)


def _load_generator(row: BenchRow, config: BenchConfig):
    """(generator, None) or (None, (status, reason))."""
    run_dir = config.run_dir(row.run)
    if not run_dir.exists():
        return None, ("not trained", f"{run_dir} does not exist")
    try:
        from mlct.inference.generate import load_generator
    except ModuleNotFoundError as e:
        return None, ("not available", f"cannot import mlct.inference.generate.load_generator ({e})")
    try:
        return load_generator(run_dir), None
    except FileNotFoundError as e:  # the folder exists but training has not written a checkpoint yet
        return None, ("not trained", str(e))


def _row_entry(row: BenchRow, config: BenchConfig) -> dict:
    entry = {"key": row.key, "label": row.label, "group": row.group, "run": row.run, "nfe": row.nfe,
             "omega": row.omega, "measured": provenance()}
    if row.run is not None:
        entry["run_dir"] = str(config.run_dir(row.run))
    return entry


def _measure_row(row: BenchRow, config: BenchConfig, evaluator, test, protocol: ProtocolConfig) -> dict:
    entry = _row_entry(row, config)
    if row.run is None:
        summary, sizes = evaluate(evaluator, test, None, protocol, row.key)
        return entry | {"status": "ok", "metrics": {k: asdict(v) for k, v in summary.items()},
                        "sizes": asdict(sizes), "aits": {}}
    generator, problem = _load_generator(row, config)
    if generator is None:
        return entry | {"status": problem[0], "reason": problem[1]}
    try:
        generator.check_controls(row.nfe, row.omega)
    except ValueError as e:  # e.g. an omega outside the run's trained range
        return entry | {"status": "not available", "reason": str(e)}

    def generate(captions: list[str], lengths: list[int], seed: int) -> list[np.ndarray]:
        return generator.generate(captions, lengths, row.nfe, row.omega, seed, cache_text=True).features

    summary, sizes = evaluate(evaluator, test, generate, protocol, row.key)
    prompt = test[0].captions[0]
    aits = {"pytorch_cpu": time_pytorch(generator, prompt, row.nfe, row.omega, config.timing_repeats,
                                        TIMING_WARMUP).as_dict()}
    if row.exported and (config.models / "manifest.json").exists():
        aits["onnxruntime_cpu"] = time_onnx(
            config.models, prompt, row.nfe, row.omega, config.timing_repeats, TIMING_WARMUP, config.threads
        ).as_dict()
    return entry | {
        "status": "ok",
        "metrics": {k: asdict(v) for k, v in summary.items()},
        "sizes": asdict(sizes),
        "aits": aits,
        "aits_prompt": prompt,
        "steps_trained": getattr(generator, "steps_trained", None),
    }


def _previous_rows(path: Path) -> dict[str, dict]:
    if not path.exists():
        return {}
    return {row["key"]: row for row in json.loads(path.read_text(encoding="utf-8"))["rows"]}


def train_test_fid(evaluator, data: Path, test, replications: int, seed: int = 0) -> dict:
    """FID between real train motions and real test motions (the evaluator's sanity check: small)."""
    train = load_split(data, "train")
    values = []
    for r in range(replications):
        rng = np.random.default_rng([seed, r, 7])
        pick = rng.choice(len(train), min(len(test), len(train)), replace=False)
        a = evaluator.embed_motions([random_crop(train[i].features, rng) for i in pick])
        b = evaluator.embed_motions([random_crop(rec.features, rng) for rec in test])
        values.append(metrics.fid(a, b))
    return asdict(metrics.mean_interval(values))


def run_bench(config: BenchConfig) -> list[Path]:
    torch.set_num_threads(config.threads)
    rows = default_rows()
    unknown = set(config.only) - {r.key for r in rows}
    if unknown:
        raise ValueError(f"unknown row keys {sorted(unknown)}; known: {[r.key for r in rows]}")
    evaluator = load_evaluator(config.evaluator)
    test = load_split(config.data, "test")
    protocol = ProtocolConfig(replications=config.replications, mm_repeats=config.mm_repeats)
    json_path = config.out / "quality.json"
    previous = _previous_rows(json_path)

    entries = []
    measured: dict[tuple, dict] = {}  # (run dir, nfe, omega) -> entry: NFE 2 and omega 4 coincide
    for row in rows:
        if config.only and row.key not in config.only:
            left_out = {"key": row.key, "label": row.label, "group": row.group, "status": "not measured",
                        "reason": "left out with --only"}
            entries.append(previous.get(row.key, left_out))
            continue
        same = (None if row.run is None else str(config.run_dir(row.run)), row.nfe, row.omega)
        if same in measured and measured[same]["status"] == "ok":
            entries.append(measured[same] | _row_entry(row, config) | {"same_as": measured[same]["key"]})
            continue
        measured[same] = _measure_row(row, config, evaluator, test, protocol)
        entries.append(measured[same])

    payload = {
        "real_train_vs_test_fid": train_test_fid(evaluator, config.data, test, config.replications),
        "meta": provenance() | {
            "data": str(config.data),
            "evaluator": str(config.evaluator),
            "runs": str(config.runs),
            "models": str(config.models),
            "test_motions": len(test),
            "replications": config.replications,
            "threads": config.threads,
            "timing_repeats": config.timing_repeats,
            "timing_warmup": TIMING_WARMUP,
            "timing_frames": MAX_FRAMES,
        },
        "rows": entries,
    }
    write_json(json_path, payload)
    md_path = write_quality_markdown(payload, config.out / "quality.md")
    return [json_path, md_path]


def run_args(args) -> list[Path]:
    from mlct.config import config_from_args, run_mapping

    run_dirs = tuple(run_mapping(item) for item in args.run_dir or ())
    return run_bench(config_from_args(BenchConfig, args, run_dirs=run_dirs))


def add_arguments(p) -> None:
    from mlct.config import add_config_arguments

    add_config_arguments(p, BenchConfig, skip=("run_dirs",), helps={
        "runs": "folder holding each row's run directory", "models": "exported ONNX models",
        "replications": "Guo et al. and the paper use 20",
        "mm_repeats": "generations per MultiModality text (30, as Guo et al.)",
        "timing_repeats": "timed generations per AITS (after warm-up)",
        "threads": "CPU threads for PyTorch and onnxruntime", "only": "row keys to run (default: all)"})
    p.add_argument("--run-dir", nargs="*", metavar="NAME=DIR",
                   help="where a run of rows.py lives when not at RUNS/NAME (ct_cpu=runs/ct_cpu_v4_student)")
