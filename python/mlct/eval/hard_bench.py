"""`mlct bench hard`: the hard R-precision protocol (mlct.eval.hard_protocol) beside the old one.

Rows: the real test motions and the shipped ONNX models at NFE 1, 2, 4, 8 on the prompt's own text
embedding, plus NFE 2 with the label table (the product's default), omega 4. Each replication draws
captions and crops as mlct.eval.protocol does (same seeds), generates one motion per test motion at
its length, and measures FID, the old R-precision, MM-Dist, Diversity and the hard R-precision, also
on held-out phrasings (drawn captions that are no training motion's caption).
"""

from __future__ import annotations

import argparse
import functools
import hashlib
import json
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mlct import SHIPPED_MODELS_DIR
from mlct.config import add_config_arguments, config_from_args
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
    from mlct.eval.labels import corpus_labels

    actions, styles = corpus_labels(data, "action"), corpus_labels(data, "style")
    return [(actions.get(r.name), styles.get(r.name)) for r in records]


def _merge_previous(path: Path, entries: list[dict]) -> list[dict]:
    """ROWS order: the new entries, and for the other rows their entry in the previous file (with
    its own `measured`, or the previous file's meta as that)."""
    previous: dict[str, dict] = {}
    if path.exists():
        old = json.loads(path.read_text(encoding="utf-8"))
        for row in old["rows"]:
            keys = ("created", "git_commit", "git_dirty", "load_average_1m", "manifest_sha256")
            previous[row["key"]] = {"measured": {k: old["meta"].get(k) for k in keys}} | row
    new = {e["key"]: e for e in entries}
    return [new.get(r.key) or previous[r.key] for r in ROWS if r.key in new or r.key in previous]


@dataclass
class _Setting:
    """What every row of one bench run shares: the test motions and the hard pools over the bank."""

    config: HardBenchConfig
    evaluator: Any
    test: list
    test_labels: list[tuple[str, str]]
    bank_size: int
    text: np.ndarray  # the bank's captions in the evaluator's text space
    hard: Any  # mlct.eval.hard_protocol.HardPools
    lookup: dict[str, int]
    seen_in_training: set[str]
    diversity_times: int
    manifest_sha256: str


def _setting(config: HardBenchConfig) -> _Setting:
    from mlct.data.corpus import load_split
    from mlct.eval.evaluator import load_evaluator
    from mlct.eval.hard_protocol import CaptionBank, HardPools, normal_text
    from mlct.eval.protocol import DIVERSITY_TIMES_MAX

    splits = {name: load_split(config.data, name) for name in ("test", "train", "val")}
    test = splits["test"][: config.limit]
    every = [r for name in ("test", "train", "val") for r in splits[name]]
    bank = CaptionBank.build(_labels(config.data, every), [r.captions for r in every])
    evaluator = load_evaluator(config.evaluator)
    print(f"embedding {len(bank.texts)} bank captions with the evaluator")
    text = evaluator.embed_texts(bank.texts)
    test_labels = _labels(config.data, test)
    return _Setting(
        config, evaluator, test, test_labels, len(bank.texts), text, HardPools(test_labels, bank, text),
        bank.lookup(), seen_in_training={normal_text(c) for r in splits["train"] for c in r.captions},
        diversity_times=min(DIVERSITY_TIMES_MAX, len(test) // 2),
        manifest_sha256=hashlib.sha256((config.models / "manifest.json").read_bytes()).hexdigest())


def _replication(row: HardRow, generate, s: _Setting, r: int) -> tuple[dict[str, float], np.ndarray, int]:
    """One replication's metrics, the distractor tier counts of its pools and its held-out motions."""
    from mlct.eval import metrics
    from mlct.eval.hard_protocol import hard_r_precision, normal_text
    from mlct.eval.protocol import draw

    # the quality bench's draws, one generation per motion (a seed each)
    one = None if generate is None else lambda caps, lengths, seed: [generate(caps[0], lengths[0], seed)]
    rng, _, captions, reference, motions = draw(s.evaluator, s.test, one, s.config.seed, r, batch_size=1)
    motion = s.evaluator.embed_motions(motions)
    caption_text = s.evaluator.embed_texts(captions)
    pools = s.hard.pools([s.lookup[normal_text(c)] for c in captions])
    old = metrics.r_precision(caption_text, motion, rng)
    top = hard_r_precision(motion, s.text, pools)
    heldout = np.array([normal_text(c) not in s.seen_in_training for c in captions])
    top_heldout = hard_r_precision(motion[heldout], s.text, pools[heldout])
    recognised = {}
    if row.understood:  # the label table's reading of the drawn captions against their labels
        pairs = list(zip([generate.recognised[c] for c in captions], s.test_labels, strict=True))
        recognised = {
            "recognised_label": float(np.mean([p == y for p, y in pairs])),
            "recognised_action": float(np.mean([p[0] == y[0] for p, y in pairs])),
        }
    values = recognised | {"fid": metrics.fid(reference, motion)}
    values |= {f"r_precision_top{k + 1}": float(old[k]) for k in range(3)}
    values |= {f"hard_top{k + 1}": float(top[k]) for k in range(3)}
    values |= {"heldout_hard_top1": float(top_heldout[0]), "heldout_hard_top3": float(top_heldout[2]),
               "mm_dist": metrics.mm_dist(caption_text, motion),
               "diversity": metrics.diversity(motion, s.diversity_times, rng)}
    return values, s.hard.tier_counts(pools), int(heldout.sum())


def _measure(row: HardRow, generate, s: _Setting, meta: dict) -> dict:
    from mlct.eval import metrics

    started = time.perf_counter()
    runs: list[dict[str, float]] = []
    tiers = np.zeros(4, np.int64)
    heldout_count = 0
    for r in range(s.config.replications):
        values, counts, heldout = _replication(row, generate, s, r)
        runs.append(values)
        tiers += counts
        heldout_count += heldout
        print(f"{row.key} replication {r + 1}/{s.config.replications}: hard R@3 {values['hard_top3']:.3f}, "
              f"old R@3 {values['r_precision_top3']:.3f}, FID {values['fid']:.5f}")
    measured = {k: meta[k] for k in ("created", "git_commit", "git_dirty", "load_average_1m")}
    measured["manifest_sha256"] = s.manifest_sha256
    return asdict(row) | {
        "omega": None if row.nfe is None else s.config.omega,
        "metrics": {k: asdict(metrics.mean_interval([x[k] for x in runs])) for k in runs[0]},
        "distractor_tiers": {
            name: float(n / (s.config.replications * len(s.test)))
            for name, n in zip(("mirror", "style", "family", "other"), tiers, strict=True)
        },
        "heldout_motions_per_replication": heldout_count / s.config.replications,
        "seconds": round(time.perf_counter() - started, 1),
        "measured": measured,
    }


def _check(config: HardBenchConfig) -> None:
    from mlct.eval import metrics

    unknown = set(config.only) - {r.key for r in ROWS}
    if unknown:
        raise ValueError(f"unknown row keys {sorted(unknown)}; known: {[r.key for r in ROWS]}")
    if config.limit is not None and config.limit < metrics.R_PRECISION_POOL:
        raise ValueError(f"--limit must be at least {metrics.R_PRECISION_POOL}, got {config.limit}")
    if config.replications < 1:
        raise ValueError(f"--replications must be at least 1, got {config.replications}")


def run_hard_bench(config: HardBenchConfig) -> list[Path]:
    import torch

    from mlct.eval.report import provenance, write_bench_files

    _check(config)
    rows = [r for r in ROWS if not config.only or r.key in config.only]
    torch.set_num_threads(config.threads)
    meta = provenance()
    started = time.perf_counter()
    s = _setting(config)
    # the ONNX generators, shared between rows
    generator = functools.cache(lambda nfe, understood: OnnxFeatures(config.models, nfe, config.omega,
                                                                     understood, config.threads))
    entries = [_measure(row, None if row.nfe is None else generator(row.nfe, row.understood), s, meta)
               for row in rows]
    if config.only:  # the rows left out keep their previous measurement
        entries = _merge_previous(config.out.with_suffix(".json"), entries)
    manifest = json.loads((config.models / "manifest.json").read_text(encoding="utf-8"))

    payload = {
        "meta": meta | {
            "data": str(config.data),
            "evaluator": str(config.evaluator),
            "models": str(config.models),
            "model_name": manifest.get("name"),
            "manifest_sha256": s.manifest_sha256,  # the label table of the understood row lives in it
            "test_motions": len(s.test),
            "bank_captions": s.bank_size,
            "replications": config.replications,
            "omega": config.omega,
            "threads": config.threads,
            "seconds": round(time.perf_counter() - started, 1),
            "load_average_1m_end": os.getloadavg()[0],
        },
        "rows": entries,
    }
    return write_bench_files(config.out, payload, hard_markdown(payload))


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
# rows of bench/quality.md whose runs are not in this checkout
NOT_REMEASURED = (
    "every PyTorch row of bench/quality.md: the MLCT NFE and omega sweeps of ct_cpu_v7_ae6 in PyTorch, "
    "the history rows (ct_cpu_v2 .. ct_cpu_v7, ct_cpu_v4_student), the latent-diffusion baselines, the "
    "short-budget ablations on the v1 latents (ct_cpu_short, ct_cpu_vanilla, ct_cpu_kl, ct_cpu_nocluster) "
    "and the cluster-count sweep; their run folders are gone"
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
        what = f"manifest.json sha256 {str(m.get('manifest_sha256'))[:12]}"
        lines.append(f"- {row['label']}: {m.get('created')}, commit {m.get('git_commit')}, {what}")
    return [*lines, ""]


def hard_markdown(payload: dict) -> str:
    from mlct.eval.report import commit_text, interval_text, markdown_table

    meta, rows = payload["meta"], payload["rows"]
    header = ["Row", *(name for _, name, _ in COLUMNS)]
    table = [
        [row["label"], *(interval_text(row["metrics"].get(k), d) for k, _, d in COLUMNS)] for row in rows
    ]
    tiers = rows[0]["distractor_tiers"] if rows else {}
    heldout = rows[0]["heldout_motions_per_replication"] if rows else 0
    return "\n".join([
        "# Quality on the hard R-precision protocol",
        "",
        f"Test split of `{meta['data']}` ({meta['test_motions']} motions), evaluator "
        f"`{meta['evaluator']}`, models `{meta['models']}` ({meta['model_name']}"
        + (f", manifest.json sha256 {meta['manifest_sha256'][:12]}" if "manifest_sha256" in meta else "")
        + "), omega "
        f"{meta['omega']:g}. Each metric: mean ± 95% "
        f"interval over {meta['replications']} replications (a subset of the quality bench's 20, to keep "
        "the CPU cost modest); each replication draws the captions and crops with the quality bench's "
        "seeds.",
        "",
        "**hard R@k**: each motion ranks its own caption against 31 distractor captions of other labels "
        "(mlct/eval/hard_protocol.py): the captions nearest to the true one in the evaluator's text "
        "space among the mirrored side's label, the same action's other styles and the same action "
        f"family, from a bank of {meta['bank_captions']} distinct captions of every split. Per pool: "
        + ", ".join(f"{v:.1f} {k}" for k, v in tiers.items())
        + " distractors on average. **held-out phrasings**: the same on the motions whose drawn caption "
        f"is no training motion's caption ({heldout:.0f} of {meta['test_motions']} per replication). "
        "**old R@k**: the quality bench's protocol (pools of 32 random test pairs, the caption ranking "
        "the motions); its R@1 counts same-label motions of the pool as misses, so R@1 is not comparable "
        "across the two protocols, R@3 is.",
        "",
        markdown_table(header, table),
        "",
        *_recognised_lines(rows),
        f"Not re-measured: {NOT_REMEASURED}. docs/RESULTS.md reads the NFE rows.",
        "",
        *_provenance_lines(rows),
        f"Written by `mlct bench hard` at commit {commit_text(meta)}, {meta['created']}, in "
        f"{meta['seconds']:.0f} s on {meta['threads']} thread(s), 1-minute load average "
        f"{meta['load_average_1m']:.2f} at the start, {meta['load_average_1m_end']:.2f} at the end. "
        f"Regenerate: `mlct bench hard --replications {meta['replications']}`.",
        "",
    ])


def run_args(args: argparse.Namespace) -> list[Path]:
    return run_hard_bench(config_from_args(HardBenchConfig, args))


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_config_arguments(p, HardBenchConfig, skip=("seed",), helps={
        "out": "writes OUT.json and OUT.md", "only": f"row keys: {', '.join(r.key for r in ROWS)}",
        "limit": "the first N test motions only (>= 32)"})
