"""`mlct bench-hard`: the hard R-precision protocol (mlct.eval.hard_protocol) beside the old one.

Rows: the real test motions, and the shipped ONNX models (public/models, the product's path:
mlct.inference.onnx_pipeline) at NFE 1, 2, 4 and 8 on the prompt's own text embedding
(understood=False) plus NFE 2 with the label table's anchor (understood=True, the product's
default), all at omega 4. Each replication draws one caption per test motion and the reference
crops exactly as mlct.eval.protocol does (same seeds, so the Real row's old-protocol numbers are
those of `mlct bench`), generates one motion per test motion at its length, and measures on the
same embeddings: FID, the old R-precision (pools of 32 random test pairs, the caption ranking
motions, Guo et al.), MM-Dist, Diversity, and the hard R-precision (each motion ranking its caption
against 31 confusable captions). The hard R-precision is also given on held-out phrasings: the
motions whose drawn caption is not, letter for letter, a caption of any training motion.

The ONNX decoder returns joints; they go back to features with canonicalize + joints_to_features
(one frame fewer, so one more frame is generated, up to the 196-frame maximum).
"""

from __future__ import annotations

import argparse
import hashlib
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from mlct import SHIPPED_MODELS_DIR
from mlct.eval.settings import BENCH_OMEGA

NFE_VALUES = (1, 2, 4, 8)
DEFAULT_OUT = Path("bench/quality_hard")


@dataclass(frozen=True)
class HardRow:
    key: str
    label: str
    nfe: int | None = None  # None: the real test motions
    understood: bool = False


ROWS = (
    HardRow("real", "Real (test motions)"),
    *(HardRow(f"onnx-nfe{k}", f"Shipped ONNX, NFE {k}, own text embedding", k) for k in NFE_VALUES),
    HardRow("onnx-nfe2-understood", "Shipped ONNX, NFE 2, label table (understood)", 2, True),
)


@dataclass(frozen=True)
class HardBenchConfig:
    data: Path = Path("data/bandai-hml")
    evaluator: Path = Path("runs/evaluator")
    models: Path = SHIPPED_MODELS_DIR
    out: Path = DEFAULT_OUT
    replications: int = 5
    omega: float = BENCH_OMEGA
    threads: int = 1
    seed: int = 0
    only: tuple[str, ...] = ()  # row keys; empty: every row
    limit: int | None = None  # the first `limit` test motions (for a quick look; >= 32)


class OnnxFeatures:
    """The shipped pipeline's stages (OnnxPipeline.generate, in its order) with each caption's text
    embedding computed once: (caption, frames, seed) -> (frames - 1, F) features."""

    def __init__(self, models: Path, nfe: int, omega: float, understood: bool, threads: int) -> None:
        from mlct.inference.onnx_pipeline import OnnxPipeline

        self.pipeline = OnnxPipeline(models, threads=threads)
        self.nfe, self.omega, _, _ = self.pipeline.check_controls(nfe, omega, 4.0, 0)
        if understood and self.pipeline.labels is None:
            raise ValueError(f"{models}/manifest.json has no label table; understood=True needs one")
        self.understood = understood
        self._conditions: dict[str, np.ndarray] = {}
        self.recognised: dict[str, tuple[str, str]] = {}  # understood: caption -> (action, style)

    def condition(self, caption: str) -> np.ndarray:
        if caption not in self._conditions:
            from mlct.inference.understanding import understand

            embedding = self.pipeline.embed(caption)
            if self.understood:
                seen = understand(embedding, self.pipeline.labels)
                self.recognised[caption] = (seen.action, seen.style[0])
                embedding = seen.conditioning
            self._conditions[caption] = embedding
        return self._conditions[caption]

    def joints(self, caption: str, frames: int, seed: int) -> np.ndarray:
        embedding = self.condition(caption)
        (reference,) = self.pipeline._run("cluster", embedding=embedding)
        trace, _ = self.pipeline._sample(embedding, reference, self.omega, seed, self.nfe)
        joints, _ = self.pipeline._decode(trace.latent.astype(np.float32), frames)
        return joints

    def __call__(self, caption: str, frames: int, seed: int) -> np.ndarray:
        from mlct.data.features import canonicalize, joints_to_features

        lo, hi = self.pipeline.frame_range
        return joints_to_features(canonicalize(self.joints(caption, min(max(frames + 1, lo), hi), seed)))


def _labels(data: Path, records) -> list[tuple[str, str]]:
    from mlct.data.corpus import read_labels

    actions, styles = read_labels(data, "action"), read_labels(data, "style")
    if actions is None or styles is None:
        raise ValueError(f"{data}/labels.json is missing: the hard protocol needs action and style labels")
    return [(actions[r.name], styles[r.name]) for r in records]


def _merge_previous(path: Path, entries: list[dict]) -> list[dict]:
    """ROWS order: the new entries, and for the other rows their entry in the previous file (with
    its own `measured`, or the previous file's meta as that)."""
    import json

    previous: dict[str, dict] = {}
    if path.exists():
        old = json.loads(path.read_text(encoding="utf-8"))
        for row in old["rows"]:
            keys = ("created", "git_commit", "git_dirty", "load_average_1m", "manifest_sha256")
            previous[row["key"]] = {"measured": {k: old["meta"].get(k) for k in keys}} | row
    new = {e["key"]: e for e in entries}
    return [new.get(r.key) or previous[r.key] for r in ROWS if r.key in new or r.key in previous]


def run_hard_bench(config: HardBenchConfig) -> list[Path]:
    import torch

    from mlct.data.corpus import load_split
    from mlct.eval import metrics
    from mlct.eval.evaluator import load_evaluator, motion_view
    from mlct.eval.hard_protocol import CaptionBank, HardPools, hard_r_precision, normal_text
    from mlct.eval.protocol import DIVERSITY_TIMES_MAX
    from mlct.eval.report import provenance, write_json
    from mlct.eval.train import random_crop

    rows = [r for r in ROWS if not config.only or r.key in config.only]
    unknown = set(config.only) - {r.key for r in ROWS}
    if unknown:
        raise ValueError(f"unknown row keys {sorted(unknown)}; known: {[r.key for r in ROWS]}")
    if config.limit is not None and config.limit < metrics.R_PRECISION_POOL:
        raise ValueError(f"--limit must be at least {metrics.R_PRECISION_POOL}, got {config.limit}")
    if config.replications < 1:
        raise ValueError(f"--replications must be at least 1, got {config.replications}")
    torch.set_num_threads(config.threads)
    meta = provenance()
    started = time.perf_counter()

    splits = {name: load_split(config.data, name) for name in ("test", "train", "val")}
    test = splits["test"][: config.limit]
    every = [r for name in ("test", "train", "val") for r in splits[name]]
    bank = CaptionBank.build(_labels(config.data, every), [r.captions for r in every])
    evaluator = load_evaluator(config.evaluator)
    print(f"embedding {len(bank.texts)} bank captions with the evaluator")
    text = evaluator.embed_texts(bank.texts)
    hard = HardPools(_labels(config.data, test), bank, text)
    lookup = bank.lookup()
    test_labels = _labels(config.data, test)
    manifest_sha256 = hashlib.sha256((config.models / "manifest.json").read_bytes()).hexdigest()
    seen_in_training = {normal_text(c) for r in splits["train"] for c in r.captions}
    diversity_times = min(DIVERSITY_TIMES_MAX, len(test) // 2)

    generators: dict[tuple[int, bool], OnnxFeatures] = {}
    entries = []
    for row in rows:
        row_start = time.perf_counter()
        if row.nfe is not None:
            key = (row.nfe, row.understood)
            if key not in generators:
                generators[key] = OnnxFeatures(
                    config.models, row.nfe, config.omega, row.understood, config.threads
                )
        runs: list[dict[str, float]] = []
        tiers = np.zeros(4, np.int64)
        heldout_count = 0
        for r in range(config.replications):
            # the draws of mlct.eval.protocol._replication, in its order
            rng = np.random.default_rng([config.seed, r])
            seeds = np.random.default_rng([config.seed, r, 1])
            captions = [rec.captions[rng.integers(len(rec.captions))] for rec in test]
            reference = evaluator.embed_motions([random_crop(rec.features, rng) for rec in test])
            if row.nfe is None:
                motions = [random_crop(rec.features, rng) for rec in test]
            else:
                generate = generators[(row.nfe, row.understood)]
                motions = [
                    generate(c, len(motion_view(rec.features)), int(seeds.integers(2**32)))
                    for c, rec in zip(captions, test, strict=True)
                ]
            motion = evaluator.embed_motions(motions)
            caption_text = evaluator.embed_texts(captions)
            own = [lookup[normal_text(c)] for c in captions]
            pools = hard.pools(own)
            tiers += hard.tier_counts(pools)
            old = metrics.r_precision(caption_text, motion, rng)
            top = hard_r_precision(motion, text, pools)
            heldout = np.array([normal_text(c) not in seen_in_training for c in captions])
            heldout_count += int(heldout.sum())
            top_heldout = hard_r_precision(motion[heldout], text, pools[heldout])
            recognised = {}
            if row.understood:  # the label table's reading of the drawn captions against their labels
                pairs = list(zip([generate.recognised[c] for c in captions], test_labels, strict=True))
                recognised = {
                    "recognised_label": float(np.mean([p == y for p, y in pairs])),
                    "recognised_action": float(np.mean([p[0] == y[0] for p, y in pairs])),
                }
            runs.append(
                recognised
                | {
                    "fid": metrics.fid(reference, motion),
                    "r_precision_top1": float(old[0]),
                    "r_precision_top2": float(old[1]),
                    "r_precision_top3": float(old[2]),
                    "hard_top1": float(top[0]),
                    "hard_top2": float(top[1]),
                    "hard_top3": float(top[2]),
                    "heldout_hard_top1": float(top_heldout[0]),
                    "heldout_hard_top3": float(top_heldout[2]),
                    "mm_dist": metrics.mm_dist(caption_text, motion),
                    "diversity": metrics.diversity(motion, diversity_times, rng),
                }
            )
            print(f"{row.key} replication {r + 1}/{config.replications}: hard R@3 {top[2]:.3f}, "
                  f"old R@3 {old[2]:.3f}, FID {runs[-1]['fid']:.5f}")
        entries.append(
            asdict(row)
            | {
                "omega": None if row.nfe is None else config.omega,
                "metrics": {k: asdict(metrics.mean_interval([x[k] for x in runs])) for k in runs[0]},
                "distractor_tiers": {
                    name: float(n / (config.replications * len(test)))
                    for name, n in zip(("mirror", "style", "family", "other"), tiers, strict=True)
                },
                "heldout_motions_per_replication": heldout_count / config.replications,
                "seconds": round(time.perf_counter() - row_start, 1),
                "measured": {k: meta[k] for k in ("created", "git_commit", "git_dirty", "load_average_1m")}
                | {"manifest_sha256": manifest_sha256},
            }
        )
    if config.only:  # the rows left out keep their previous measurement
        entries = _merge_previous(config.out.with_suffix(".json"), entries)

    model_name = next(iter(generators.values())).pipeline.manifest.get("name") if generators else None
    payload = {
        "meta": meta
        | {
            "data": str(config.data),
            "evaluator": str(config.evaluator),
            "models": str(config.models),
            "model_name": model_name,
            # the label table of the understood row lives in the manifest: which one was measured
            "manifest_sha256": manifest_sha256,
            "test_motions": len(test),
            "bank_captions": len(bank.texts),
            "replications": config.replications,
            "omega": config.omega,
            "threads": config.threads,
            "seconds": round(time.perf_counter() - started, 1),
            "load_average_1m_end": os.getloadavg()[0],
        },
        "rows": entries,
    }
    config.out.parent.mkdir(parents=True, exist_ok=True)
    json_path = config.out.with_suffix(".json")
    write_json(json_path, payload)
    md_path = write_hard_markdown(payload, config.out.with_suffix(".md"))
    return [json_path, md_path]


COLUMNS = [  # (metric key, column, decimals)
    ("hard_top1", "hard R@1 ↑", 3),
    ("hard_top2", "hard R@2 ↑", 3),
    ("hard_top3", "hard R@3 ↑", 3),
    ("heldout_hard_top3", "hard R@3, held-out phrasings ↑", 3),
    ("r_precision_top1", "old R@1 ↑", 3),
    ("r_precision_top3", "old R@3 ↑", 3),
    ("fid", "FID ↓", 5),
    ("mm_dist", "MM-Dist ↓", 3),
    ("diversity", "Diversity →", 3),
]
# rows of bench/quality.md whose runs are not in this checkout (runs/ holds only runs/evaluator)
NOT_REMEASURED = (
    "every PyTorch row of bench/quality.md: the MLCT NFE and omega sweeps of ct_cpu_v7_ae6 in PyTorch, "
    "the history rows (ct_cpu_v2 .. ct_cpu_v7, ct_cpu_v4_student), the latent-diffusion baselines, the "
    "short-budget ablations and the cluster-count sweep; their run folders are gone, so only the shipped "
    "model (as ONNX) and the real motions are measured here"
)


def _recognised_lines(rows: list[dict]) -> list[str]:
    from mlct.eval.report import interval_text

    lines = []
    for row in rows:
        m = row["metrics"]
        if "recognised_label" in m:
            lines += [
                f"{row['label']}: the label table recognised the drawn caption's own (action, style) for "
                f"{interval_text(m['recognised_label'], 3)} of the test motions (its action for "
                f"{interval_text(m['recognised_action'], 3)}); a caption read as another pair is generated "
                "as that pair.",
                "",
            ]
    return lines


def _provenance_lines(rows: list[dict]) -> list[str]:
    stamps = {(r.get("measured") or {}).get("created") for r in rows}
    if len(stamps) <= 1:
        return []
    lines = ["Rows measured at different times (`--only`):", ""]
    for row in rows:
        m = row.get("measured") or {}
        lines.append(
            f"- {row['label']}: {m.get('created')}, commit {m.get('git_commit')}, manifest.json sha256 "
            f"{str(m.get('manifest_sha256'))[:12]}"
        )
    return [*lines, ""]


def write_hard_markdown(payload: dict, path: Path) -> Path:
    from mlct.eval.report import commit_text, interval_text, markdown_table

    meta, rows = payload["meta"], payload["rows"]
    header = ["Row", *(name for _, name, _ in COLUMNS)]
    table = [
        [row["label"], *(interval_text(row["metrics"].get(k), d) for k, _, d in COLUMNS)] for row in rows
    ]
    tiers = rows[0]["distractor_tiers"] if rows else {}
    heldout = rows[0]["heldout_motions_per_replication"] if rows else 0
    text = "\n".join(
        [
            "# Quality on the hard R-precision protocol",
            "",
            f"Test split of `{meta['data']}` ({meta['test_motions']} motions), evaluator "
            f"`{meta['evaluator']}`, models `{meta['models']}` ({meta['model_name']}"
            + (f", manifest.json sha256 {meta['manifest_sha256'][:12]}" if "manifest_sha256" in meta else "")
            + "), omega "
            f"{meta['omega']:g}. Each metric: mean ± 95% "
            f"interval over {meta['replications']} replications (a subset of `mlct bench`'s 20, to keep the "
            "CPU cost modest); each replication draws the captions and crops with `mlct bench`'s seeds.",
            "",
            "**hard R@k**: each motion ranks its own caption against 31 distractor captions of other labels "
            "(mlct/eval/hard_protocol.py): the captions nearest to the true one in the evaluator's text "
            "space among the mirrored side's label, the same action's other styles and the same action "
            f"family, from a bank of {meta['bank_captions']} distinct captions of every split. Per pool: "
            + ", ".join(f"{v:.1f} {k}" for k, v in tiers.items())
            + " distractors on average. **held-out phrasings**: the same on the motions whose drawn caption "
            f"is no training motion's caption ({heldout:.0f} of {meta['test_motions']} per replication). "
            "**old R@k**: `mlct bench`'s protocol (pools of 32 random test pairs, the caption ranking the "
            "motions); its R@1 counts same-label motions of the pool as misses, so R@1 is not comparable "
            "across the two protocols, R@3 is.",
            "",
            markdown_table(header, table),
            "",
            *_recognised_lines(rows),
            f"Not re-measured: {NOT_REMEASURED}. docs/NFE.md reads the NFE rows.",
            "",
            *_provenance_lines(rows),
            f"Written by `mlct bench-hard` at commit {commit_text(meta)}, {meta['created']}, in "
            f"{meta['seconds']:.0f} s on {meta['threads']} thread(s), 1-minute load average "
            f"{meta['load_average_1m']:.2f} at the start, {meta['load_average_1m_end']:.2f} at the end. "
            f"Regenerate: `mlct bench-hard --replications {meta['replications']}`.",
            "",
        ]
    )
    path.write_text(text, encoding="utf-8")
    return path


def _cmd(args: argparse.Namespace) -> int:
    config = HardBenchConfig(
        data=args.data,
        evaluator=args.evaluator,
        models=args.models,
        out=args.out,
        replications=args.replications,
        omega=args.omega,
        threads=args.threads,
        only=tuple(args.only or ()),
        limit=args.limit,
    )
    for path in run_hard_bench(config):
        print(f"wrote {path}")
    return 0


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "bench-hard",
        help="R-precision on confusable pools beside the old protocol: real motions, ONNX NFE 1-8",
    )
    d = HardBenchConfig()
    p.add_argument("--data", type=Path, default=d.data)
    p.add_argument("--evaluator", type=Path, default=d.evaluator)
    p.add_argument("--models", type=Path, default=d.models)
    p.add_argument("--out", type=Path, default=d.out, help="writes OUT.json and OUT.md")
    p.add_argument("--replications", type=int, default=d.replications)
    p.add_argument("--omega", type=float, default=d.omega)
    p.add_argument("--threads", type=int, default=d.threads)
    p.add_argument("--only", nargs="*", help=f"row keys: {', '.join(r.key for r in ROWS)}")
    p.add_argument("--limit", type=int, default=None, help="the first N test motions only (>= 32)")
    p.set_defaults(func=_cmd)
