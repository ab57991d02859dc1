"""`mlct bench physics`: the clean-up's effect on physical plausibility and quality.

Generated (one motion per test record from the ONNX models: its first caption at its length, seed =
its index) and real test motions, each as they are and after mlct.inference.cleanup: skating,
penetration, jerk (mlct.eval.physics), bone-length spread; with a trained evaluator FID and
R-precision; the wrist swings of the wave and punch prompts; the jitter references of CleanupConfig
measured again; and the browser clean-up's time (bench/physics_ts.json) copied in.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mlct.config import add_config_arguments, config_from_args
from mlct.eval import physics
from mlct.eval.labels import action_prompt, corpus_labels, wrist_swings
from mlct.eval.settings import BENCH_NFE, BENCH_OMEGA
from mlct.inference import cleanup as C

SWING_LABELS = ("wave-right-hand", "wave-left-hand", "wave-both-hands", "byebye", "punch")
WRISTS = (20, 21)
MIRROR = (0, 2, 1, 3, 5, 4, 6, 8, 7, 9, 11, 10, 12, 14, 13, 15, 17, 16, 19, 18, 21, 20)
R_PRECISION_SHUFFLES = 20
SPLIT = "test"  # whose records are generated and compared (the clean-up's settings were chosen on val)
TARGETS = {  # with the clean-up, against real test motions
    "skating_vs_real": 1.2, "penetration_m": 0.001, "penetration_ratio": 0.05, "jerk_vs_real": 1.2,
    "bone_spread_mm": 1.0, "quality_change": 0.05, "browser_ms": 2.0,
}


@dataclass(frozen=True)
class PhysicsBenchConfig:
    data: Path = Path("data/bandai-hml")
    models: Path = Path("public/models")
    evaluator: Path = Path("runs/evaluator")
    out: Path = Path("bench/physics")  # writes .json and .md
    ts_timing: Path = Path("bench/physics_ts.json")
    limit: int | None = None  # the first N records only
    swing_seeds: int = 5
    nfe: int = BENCH_NFE
    omega: float = BENCH_OMEGA
    threads: int = 1


# ---------------------------------------------------------------- measures
def bone_spread_mm(joints: np.ndarray) -> np.ndarray:
    """(21,) max - min length of each bone over the motion, millimetres."""
    lengths = np.linalg.norm(joints[:, 1:] - joints[:, list(C.PARENTS[1:])], axis=-1)
    return (lengths.max(0) - lengths.min(0)) * 1e3


def peak_wrist_speed(joints: np.ndarray, fps: float) -> float:
    if len(joints) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(joints[:, list(WRISTS)], axis=0), axis=-1).max() * fps)


def set_summary(motions: list[np.ndarray]) -> dict:
    spreads = np.array([bone_spread_mm(m) for m in motions])
    return physics.mean_plausibility(motions).as_dict() | {
        "bone_spread_mm_mean_of_max": float(spreads.max(1).mean()),
        "bone_spread_mm_max": float(spreads.max()),
        "bone_spread_mm_per_bone_mean": [round(float(v), 3) for v in spreads.mean(0)],
    }


def timed_cleanup(motions: list[np.ndarray]) -> tuple[list[np.ndarray], float]:
    """(cleaned motions, median milliseconds per motion)."""
    out, ms = [], []
    for m in motions:
        start = time.perf_counter()
        out.append(C.cleanup(m))
        ms.append((time.perf_counter() - start) * 1e3)
    return out, float(np.median(ms))


def jitter_reference(train_joints: list[np.ndarray]) -> np.ndarray:
    """(22,) per joint, the median over motions of the RMS of the band above the Savitzky-Golay
    fit, left and right averaged: how CleanupConfig.jitter_rms_m was made."""
    rms = np.array([np.sqrt(np.mean((j - C.savgol(j)) ** 2, axis=(0, 2))) for j in train_joints])
    median = np.median(rms, axis=0)
    return (median + median[list(MIRROR)]) / 2.0


# ---------------------------------------------------------------- evaluator
def motion_embeddings(evaluator, motions: list[np.ndarray]) -> np.ndarray:
    """The evaluator's embeddings of joint motions, through the features HumanML3D computes."""
    from mlct.data.features import canonicalize, joints_to_features

    return evaluator.embed_motions([joints_to_features(canonicalize(m)) for m in motions])


def quality(real: np.ndarray, gen: np.ndarray, text: np.ndarray) -> dict:
    """FID against the real test motions' embeddings and R-precision top 1-3 of the captions
    (pools of 32, mean over 20 shuffles)."""
    from mlct.eval import metrics

    hits = np.mean([metrics.r_precision(text, gen, np.random.default_rng([0, r]))
                    for r in range(R_PRECISION_SHUFFLES)], 0)
    top = {f"r_precision_top{k + 1}": float(h) for k, h in enumerate(hits)}
    return {"fid": metrics.fid(real, gen), **top}


def train_test_fid(evaluator, train, real_test: np.ndarray) -> float:
    """FID between as many real training motions (a seeded choice) as test motions and the real
    test motions: the size of FID differences that sampling alone makes."""
    from mlct.eval import metrics

    pick = np.random.default_rng(0).choice(len(train), min(len(train), len(real_test)), replace=False)
    return metrics.fid(evaluator.embed_motions([train[i].features for i in pick]), real_test)


def quality_section(config: PhysicsBenchConfig, test, train, raw: list[np.ndarray],
                    clean: list[np.ndarray]) -> dict:
    from mlct.eval.evaluator import CHECKPOINT_NAME, load_evaluator

    if not (config.evaluator / CHECKPOINT_NAME).exists():
        return {"status": "not measured", "reason": f"no trained evaluator in {config.evaluator}"}
    evaluator = load_evaluator(config.evaluator)
    real = evaluator.embed_motions([r.features for r in test])
    text = evaluator.embed_texts([r.captions[0] for r in test])
    raw_emb, clean_emb = motion_embeddings(evaluator, raw), motion_embeddings(evaluator, clean)
    before, after = quality(real, raw_emb, text), quality(real, clean_emb, text)
    change = {k: (after[k] - before[k]) / abs(before[k]) if before[k] else 0.0 for k in before}
    return {"status": "ok", "real_train_vs_test_fid": train_test_fid(evaluator, train, real),
            "evaluator": str(config.evaluator), "raw": before, "cleaned": after, "relative_change": change}


# ---------------------------------------------------------------- generation
def generate_for_records(pipeline, test, config: PhysicsBenchConfig) -> list[np.ndarray]:
    """One motion per record: its first caption at its length (within the models' range), seed = index."""
    lo, hi = pipeline.frame_range
    seconds = [int(np.clip(r.length, lo, hi)) / pipeline.fps for r in test]
    return [pipeline.generate(r.captions[0], config.nfe, config.omega, s, i).joints.astype(np.float64)
            for i, (r, s) in enumerate(zip(test, seconds, strict=True))]


def swing_entry(raw: np.ndarray, fps: float) -> dict:
    """Wrist swings and peak wrist speed of joints as they are and after the clean-up."""
    clean = C.cleanup(raw)
    return {"swings_raw": wrist_swings(raw), "swings_cleaned": wrist_swings(clean),
            "peak_wrist_m_s_raw": peak_wrist_speed(raw, fps),
            "peak_wrist_m_s_cleaned": peak_wrist_speed(clean, fps)}


def swing_section(pipeline, config: PhysicsBenchConfig, train, label_of: dict[str, str]) -> dict:
    from mlct.data.features import features_to_joints

    rows = []
    real_rows = []
    lo, hi = pipeline.frame_range
    for label in SWING_LABELS:
        real = [r for r in train if label_of.get(r.name) == label]
        frames = int(np.clip(round(float(np.median([r.length for r in real]))), lo, hi)) if real else 80
        prompt = action_prompt(label)
        for seed in range(config.swing_seeds):
            raw = pipeline.generate(prompt, config.nfe, config.omega, frames / pipeline.fps, seed).joints
            entry = swing_entry(raw.astype(np.float64), pipeline.fps)
            rows.append({"label": label, "prompt": prompt, "seed": seed, "frames": frames} | entry)
        for record in real[: config.swing_seeds * 2]:
            entry = swing_entry(features_to_joints(record.features), pipeline.fps)
            real_rows.append({"label": label, "motion": record.name} | entry)
    return {"generated": rows, "real": real_rows}


# ---------------------------------------------------------------- the bench
def targets(payload: dict) -> list[dict]:
    real = payload["sets"]["real"]["raw"]
    gen = payload["sets"]["generated"]["cleaned"]
    rows = [
        ("skating ratio <= 1.2x real", gen["skating_ratio"],
         TARGETS["skating_vs_real"] * real["skating_ratio"]),
        ("penetration mean <= 1 mm (m)", gen["penetration_m"], TARGETS["penetration_m"]),
        ("penetration frames <= 5%", gen["penetration_ratio"], TARGETS["penetration_ratio"]),
        ("jerk <= 1.2x real (m/s^3)", gen["jerk_m_s3"], TARGETS["jerk_vs_real"] * real["jerk_m_s3"]),
        ("every bone constant within 1 mm (largest spread, mm)", gen["bone_spread_mm_max"],
         TARGETS["bone_spread_mm"]),
    ]
    q = payload["quality"]
    if q["status"] == "ok":
        # one-sided: the clean-up must not cost quality; a lower FID or a higher R-precision is no miss
        change, limit = q["relative_change"], TARGETS["quality_change"]
        rows.append(("fid at most 5% above the uncleaned (relative rise)", change["fid"], limit))
        for key in ("r_precision_top1", "r_precision_top3"):
            rows.append((f"{key} at most 5% below the uncleaned (relative drop)", -change[key], limit))
    ts = payload.get("browser_timing")
    if ts:
        chromium, limit = ts["chromium"], TARGETS["browser_ms"]
        rows += [
            ("browser clean-up of 196 frames <= 2 ms, warm (median ms, Chromium)",
             chromium["warm"]["median_ms"], limit),
            ("browser clean-up of 196 frames <= 2 ms, a page's first "
             "(median ms, Chromium, after its warm-up)",
             chromium["after_warm_up"]["first_call_ms"][0], limit),
        ]
    return [
        {"target": name, "value": float(v), "limit": float(limit), "met": bool(v <= limit)}
        for name, v, limit in rows
    ]


def browser_cost(ts: dict) -> list[str]:
    """scripts/bench-cleanup.mjs's numbers: where the page runs the clean-up, first calls and warm."""
    c, n = ts["chromium"], ts["node"]
    w = c["after_warm_up"]
    ms = lambda values: ", ".join(f"{v:.2f}" for v in values)  # noqa: E731
    return [
        "",
        f"Browser clean-up (web/src/motion/cleanup.ts), 196 frames, {c['where']}, {c['engine']} on "
        f"{ts['cpu']} ({ts['cpu_count']} cores, load average {ts['load_average_1m']:.1f}), "
        f"`node scripts/bench-cleanup.mjs`, {ts['created']}:",
        "",
        "| | call 1 | calls 2-5 | warm median / p90 |",
        "| --- | --- | --- | --- |",
        f"| Chromium, a cold page (median of {c['pages']}) | {c['first_call_ms'][0]:.2f} ms | "
        f"{ms(c['first_call_ms'][1:])} ms | |",
        f"| Chromium, after the page's warm-up ({w['warm_up_calls']} calls of a 2 s walk, "
        f"{w['warm_up_total_ms']:.0f} ms in all, longest {w['warm_up_longest_call_ms']:.1f} ms) | "
        f"{w['first_call_ms'][0]:.2f} ms | {ms(w['first_call_ms'][1:])} ms | |",
        f"| Chromium, warm ({c['warm']['repeats']} calls after {c['warm']['warm_up']}) | | | "
        f"{c['warm']['median_ms']:.2f} / {c['warm']['p90_ms']:.2f} ms |",
        f"| {n['engine']}, one process | {n['first_call_ms'][0]:.2f} ms | {ms(n['first_call_ms'][1:])} ms | "
        f"{n['warm']['median_ms']:.2f} / {n['warm']['p90_ms']:.2f} ms |",
    ]


def run_physics_bench(config: PhysicsBenchConfig) -> list[Path]:
    from mlct.data.corpus import load_split
    from mlct.data.features import features_to_joints
    from mlct.eval.report import provenance, write_bench_files
    from mlct.inference.onnx_pipeline import OnnxPipeline

    if config.limit is not None and config.limit < 32:
        raise ValueError(f"--limit must be at least 32 (one R-precision pool), got {config.limit}")
    pipeline = OnnxPipeline(config.models, threads=config.threads)
    test = load_split(config.data, SPLIT)[: config.limit]
    train = load_split(config.data, "train")
    label_of = corpus_labels(config.data, "action", required=False)

    generated = generate_for_records(pipeline, test, config)
    real = [features_to_joints(r.features) for r in test]
    generated_clean, gen_ms = timed_cleanup(generated)
    real_clean, _ = timed_cleanup(real)
    measured = jitter_reference([features_to_joints(r.features) for r in train])

    payload = {
        "meta": provenance() | {
            "data": str(config.data),
            "models": str(config.models),
            "model_name": pipeline.manifest.get("name"),
            "nfe": config.nfe,
            "omega": config.omega,
            "split": SPLIT,
            "generated": f"one motion per {SPLIT}-split record: its first caption at its length, "
            "seed = index",
            "test_motions": len(test),
            "cleanup_config": C.DEFAULT.as_dict(),
        },
        "sets": {
            "generated": {"motions": len(generated), "raw": set_summary(generated),
                          "cleaned": set_summary(generated_clean)},
            "real": {"motions": len(real), "raw": set_summary(real), "cleaned": set_summary(real_clean)},
        },
        "jitter_reference": {
            "measured_m": [round(float(v), 6) for v in measured],
            "config_m": list(C.DEFAULT.jitter_rms_m),
            "train_motions": len(train),
        },
        "python_cleanup_ms_median": gen_ms,
        "swings": swing_section(pipeline, config, train, label_of),
        "quality": quality_section(config, test, train, generated, generated_clean),
    }
    if config.ts_timing.exists():
        payload["browser_timing"] = json.loads(config.ts_timing.read_text(encoding="utf-8"))
    payload["targets"] = targets(payload)
    return write_bench_files(config.out, payload, render_markdown(payload))


# ---------------------------------------------------------------- markdown
def _physics_table(sets: dict, split: str) -> str:
    from mlct.eval.report import markdown_table

    rows = []
    for name, label in (("generated", "generated"), ("real", f"real {split}")):
        for stage in ("raw", "cleaned"):
            s = sets[name][stage]
            rows.append([
                f"{label}, {'as they are' if stage == 'raw' else 'cleaned'}", str(sets[name]["motions"]),
                f"{s['skating_ratio']:.3f}", f"{s['penetration_m'] * 1e3:.3f}",
                f"{s['penetration_ratio'] * 100:.1f}", f"{s['jerk_m_s3']:.1f}",
                f"{s['bone_spread_mm_mean_of_max']:.2f}", f"{s['bone_spread_mm_max']:.2f}",
            ])
    header = ["motions", "n", "skating ratio", "penetration mean (mm)", "penetration frames (%)",
              "jerk (m/s³)", "bone spread, mean of largest (mm)", "bone spread, largest (mm)"]
    return markdown_table(header, rows)


def _before_after(items: list[dict], key: str, digits: int) -> str:
    before = np.mean([r[f"{key}_raw"] for r in items])
    after = np.mean([r[f"{key}_cleaned"] for r in items])
    return f"{before:.{digits}f} → {after:.{digits}f}"


def _swing_lines(swings: dict) -> list[str]:
    from mlct.eval.report import markdown_table

    rows = []
    for source in ("generated", "real"):
        by_label: dict[str, list[dict]] = {}
        for r in swings[source]:
            by_label.setdefault(r["label"], []).append(r)
        rows += [[source, label, str(len(items)), _before_after(items, "swings", 1),
                  _before_after(items, "peak_wrist_m_s", 2)] for label, items in by_label.items()]
    header = ["motions", "label", "n", "wrist swings (mean)", "peak wrist speed m/s (mean)"]
    return [markdown_table(header, rows)]


def render_markdown(payload: dict) -> str:
    from mlct.eval.report import commit_text, markdown_table

    meta = payload["meta"]
    lines = [
        "# Physical plausibility with and without the clean-up",
        "",
        f"Measured {meta['created']} at commit {commit_text(meta)} by `mlct bench physics` on "
        f"{meta['processor']} ({meta['cpu_count']} cores, load {meta['load_average_1m']:.1f}); "
        "the algorithm is docs/CLEANUP.md's (mlct.inference.cleanup, web/src/motion/cleanup.ts).",
        "",
        f"Generated: {meta['generated']}, from the shipped models ({meta['model_name']}), NFE {meta['nfe']}, "
        f"ω {meta['omega']:g}. Real: the {meta['test_motions']} {meta.get('split', 'test')}-split motions of "
        f"{meta['data']}.",
        "",
        _physics_table(payload["sets"], meta.get("split", "test")),
        "",
        "Skating: a foot joint within 5 cm of the floor moving faster than 0.5 m/s (GMD's definition); "
        "penetration: the lowest ankle or foot joint below y = 0; jerk: mean |d³x/dt³| over joints; bone "
        "spread: max − min of a bone's length within a motion.",
        "",
        "## Targets (generated motions, cleaned)",
        "",
        markdown_table(["target", "value", "limit", "met"], [
            [t["target"], f"{t['value']:.4g}", f"{t['limit']:.4g}", "yes" if t["met"] else "**no**"]
            for t in payload["targets"]]),
        "",
        "## Quality (evaluator)",
        "",
    ]
    q = payload["quality"]
    if q["status"] == "ok":
        keys = ["fid", "r_precision_top1", "r_precision_top2", "r_precision_top3"]
        lines += [
            markdown_table(["generated motions", *keys], [
                ["as they are", *(f"{q['raw'][k]:.5f}" for k in keys)],
                ["cleaned", *(f"{q['cleaned'][k]:.5f}" for k in keys)],
                ["relative change", *(f"{q['relative_change'][k]:+.1%}" for k in keys)]]),
            "",
            f"Evaluator {q['evaluator']}; features computed from the joints for both rows; FID against the "
            f"real {meta.get('split', 'test')} motions; R-precision in pools of 32, mean of 20 shuffles."
            + (" For scale, FID between as many real training motions and the real "
               f"{meta.get('split', 'test')} motions: {q['real_train_vs_test_fid']:.5f}."
               if q.get("real_train_vs_test_fid") else ""),
        ]
    else:
        lines.append(f"Not measured: {q['reason']}.")
    lines += [
        "",
        "## The action kept: wrist swings",
        "",
        *_swing_lines(payload["swings"]),
        "",
        'Generated: "a person <label>" at the label\'s median training length, seeds 0 to '
        f"{max(r['seed'] for r in payload['swings']['generated'])}; real: training motions of the label. "
        "A swing is a peak of a wrist coordinate relative to the pelvis standing 5 cm above its valleys; "
        "the peak wrist speed is the largest frame-to-frame speed, which jitter inflates.",
        "",
        "## Cost",
        "",
        f"Python (numpy) clean-up: median {payload['python_cleanup_ms_median']:.1f} ms per generated motion.",
    ]
    ts = payload.get("browser_timing")
    if ts:
        lines += browser_cost(ts)
    else:
        lines.append("Browser clean-up: not measured (run `node scripts/bench-cleanup.mjs` first).")
    ref = payload["jitter_reference"]
    diff = np.abs(np.array(ref["measured_m"]) - np.array(ref["config_m"])).max() * 1e3
    lines += [
        "",
        "## Jitter references",
        "",
        f"Measured again on the {ref['train_motions']} training motions: the largest difference from "
        f"CleanupConfig.jitter_rms_m is {diff:.3f} mm.",
        "",
    ]
    return "\n".join(lines)


# ---------------------------------------------------------------- CLI
def run_args(args: argparse.Namespace) -> list[Path]:
    return run_physics_bench(config_from_args(PhysicsBenchConfig, args))


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_config_arguments(p, PhysicsBenchConfig, skip=("nfe", "omega"), helps={
        "out": "writes OUT.json and OUT.md",
        "ts_timing": "scripts/bench-cleanup.mjs's output, copied in when present",
        "limit": "the first N records only (default: all)", "threads": "onnxruntime threads"})
