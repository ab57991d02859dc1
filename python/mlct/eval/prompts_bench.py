"""`mlct bench prompts`: the share of a frozen prompt set (mlct.eval.prompt_sets) whose generated
motions are recognised as the asked action label.

Every prompt is generated with seeds 0..seeds-1 through the exported ONNX models (`--models`) at its
label's typical length (mlct.eval.labels.typical_frames), and recognised from the real training
motions in the trained evaluator's motion space (`labelwise_labels`, docs/RESULTS.md): the text side
plays no part, so a prompt's wording cannot help its own score. A row reports the share overall, per
label and per style, where the misses went, and the same for the canonical prompts ("a person
<label's first phrasing>"); the recogniser on the real test motions is its ceiling.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shlex
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mlct import SHIPPED_MODELS_DIR
from mlct.config import add_config_arguments, config_from_args
from mlct.eval.labels import action_prompt, corpus_labels, typical_frames
from mlct.eval.prompt_sets import PromptCase, load_prompt_set, prompt_set_path, prompt_set_sha256
from mlct.eval.report import markdown_table
from mlct.eval.settings import BENCH_NFE, BENCH_OMEGA

DEFAULT_OUT = Path("bench/prompts")
HELDOUT_SET = "heldout"


@dataclass(frozen=True)
class Outcome:
    """One generated motion: what was asked and what the recogniser saw."""

    prompt_id: str
    action: str
    style: str
    seed: int
    recognised: str


@dataclass(frozen=True)
class PromptBenchConfig:
    prompt_set: str = "selection"  # a set name in tests/prompts or a .jsonl path
    models: Path = SHIPPED_MODELS_DIR
    name: str | None = None  # the row's name (default: the models folder and the set)
    data: Path = Path("data/bandai-hml")
    evaluator: Path = Path("runs/evaluator")
    out: Path = DEFAULT_OUT  # writes <out>.json and <out>.md
    seeds: int = 5
    nfe: int = BENCH_NFE
    omega: float = BENCH_OMEGA
    k: int = 5
    threads: int = 1
    add: bool = False  # keep <out>.json's other rows
    project: str = "label-table"  # what the denoiser gets for a prompt (PROJECTIONS)
    command: str = ""  # the command line, for the report

    def row_name(self) -> str:
        if self.name:
            return self.name
        source = f"onnx {display_path(self.models)}"
        projected = "" if self.project == "label-table" else f" + {self.project} projection"
        return f"{source}{projected}, {RULE} recogniser / {Path(self.prompt_set).stem}"


def display_path(path: Path) -> str:
    """A path relative to the working directory when it lies inside it (reports name no machine)."""
    try:
        return str(Path(path).resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


# ---------------------------------------------------------------- the report's arithmetic
def share_table(outcomes: Sequence[Outcome], key: Callable[[Outcome], str]) -> dict[str, dict]:
    """Per group (key of the outcome): how many motions and the share recognised as asked."""
    groups: dict[str, list[bool]] = {}
    for o in outcomes:
        groups.setdefault(key(o), []).append(o.recognised == o.action)
    return {g: {"n": len(hits), "share": sum(hits) / len(hits)} for g, hits in sorted(groups.items())}


def confusions(outcomes: Sequence[Outcome]) -> dict[str, dict[str, int]]:
    """For each asked label with misses: which labels its missed motions were recognised as, most
    frequent first."""
    out: dict[str, Counter] = {}
    for o in outcomes:
        if o.recognised != o.action:
            out.setdefault(o.action, Counter())[o.recognised] += 1
    return {a: dict(c.most_common()) for a, c in sorted(out.items())}


BOOTSTRAP_RESAMPLES = 2000


def prompt_bootstrap_ci95(outcomes: Sequence[Outcome], resamples: int = BOOTSTRAP_RESAMPLES) -> float:
    """Half-width of the 95% interval of the overall share, resampling prompts (a prompt's seeds are
    not independent draws of what people type, so the prompt is the unit)."""
    hits: dict[str, list[bool]] = {}
    for o in outcomes:
        hits.setdefault(o.prompt_id, []).append(o.recognised == o.action)
    per = np.array([(sum(h), len(h)) for h in hits.values()], dtype=np.float64)
    idx = np.random.default_rng(0).integers(0, len(per), size=(resamples, len(per)))
    shares = per[idx, 0].sum(1) / per[idx, 1].sum(1)
    lo, hi = np.percentile(shares, [2.5, 97.5])
    return float((hi - lo) / 2)


def paired_difference(a: dict, b: dict, resamples: int = BOOTSTRAP_RESAMPLES) -> tuple[float, float]:
    """(share of b - share of a, 95% half-width) over the prompts both summaries measured, resampling
    the prompts jointly: both rows saw the same prompts, so their difference is known better than
    their separate intervals say."""
    ids = sorted(set(a["hits_per_prompt"]) & set(b["hits_per_prompt"]))
    if not ids:
        raise ValueError("the two rows share no prompt")
    ha, hb = (np.array([s["hits_per_prompt"][i] for i in ids], dtype=np.float64) for s in (a, b))
    idx = np.random.default_rng(0).integers(0, len(ids), size=(resamples, len(ids)))
    diffs = hb[idx, 0].sum(1) / hb[idx, 1].sum(1) - ha[idx, 0].sum(1) / ha[idx, 1].sum(1)
    lo, hi = np.percentile(diffs, [2.5, 97.5])
    return float(hb[:, 0].sum() / hb[:, 1].sum() - ha[:, 0].sum() / ha[:, 1].sum()), float((hi - lo) / 2)


def summarise(outcomes: Sequence[Outcome]) -> dict:
    """Overall share, per label, per style, the confusions and every prompt's recognised labels."""
    if not outcomes:
        raise ValueError("no generated motions to summarise")
    per_prompt: dict[str, list[str]] = {}
    hits: dict[str, list[int]] = {}
    for o in outcomes:
        per_prompt.setdefault(o.prompt_id, []).append(o.recognised)
        h = hits.setdefault(o.prompt_id, [0, 0])
        h[0] += o.recognised == o.action
        h[1] += 1
    return {
        "n": len(outcomes),
        "share": float(np.mean([o.recognised == o.action for o in outcomes])),
        "ci95": prompt_bootstrap_ci95(outcomes),
        "per_label": share_table(outcomes, lambda o: o.action),
        "per_style": share_table(outcomes, lambda o: o.style),
        "confusions": confusions(outcomes),
        "per_prompt": per_prompt,
        "hits_per_prompt": hits,  # id -> [motions recognised as asked, motions]
    }


def labels_at_least(summary: dict, threshold: float) -> int:
    return sum(1 for v in summary["per_label"].values() if v["share"] >= threshold)


# ---------------------------------------------------------------- recognition
def labelwise_labels(query: np.ndarray, bank: np.ndarray, labels: np.ndarray, k: int) -> np.ndarray:
    """The label whose own k nearest rows of `bank` are nearest on average (cosine), for every row
    of `query`; a label with fewer than k rows uses all of them, so it can name a label with fewer
    than k motions (respond and punch have 2), where the majority of the k nearest cannot."""
    q = query / np.linalg.norm(query, axis=1, keepdims=True)
    b = bank / np.linalg.norm(bank, axis=1, keepdims=True)
    sim = q @ b.T
    names = sorted(set(labels.tolist()))
    scores = np.empty((len(q), len(names)))
    for j, name in enumerate(names):
        own = np.sort(sim[:, labels == name], axis=1)[:, ::-1]
        scores[:, j] = own[:, : min(k, own.shape[1])].mean(axis=1)
    return np.array(names)[np.argmax(scores, axis=1)]


RULE = "labelwise"  # the rule rows name in the report (rows before 2026-12-21: "majority")


@dataclass(frozen=True)
class Recogniser:
    """Evaluator motion embeddings against the real training motions' (bank), by labelwise_labels."""

    evaluator: object
    bank: np.ndarray
    bank_labels: np.ndarray
    k: int

    def __call__(self, features: Sequence[np.ndarray]) -> list[str]:
        emb = self.evaluator.embed_motions(list(features))  # type: ignore[attr-defined]
        return labelwise_labels(emb, self.bank, self.bank_labels, self.k).tolist()


@dataclass(frozen=True)
class Corpus:
    """What the benchmark needs of the prepared corpus: the labelled train and test motions."""

    train: list
    test: list
    action_of: dict[str, str]
    style_of: dict[str, str]

    def typical_seconds(self, action: str, fps: float) -> float:
        """The label's median training length (mlct.eval.labels.typical_frames), in seconds."""
        return typical_frames(self.train, self.action_of, action) / fps


def load_corpus(data: Path) -> Corpus:
    from mlct.data.corpus import load_split

    action_of = corpus_labels(data, "action")
    style_of = corpus_labels(data, "style", required=False)
    train, test = ([r for r in load_split(data, s) if r.name in action_of] for s in ("train", "test"))
    if not train:
        raise ValueError(f"{data}: no labelled training motions; prepare it with `mlct prepare-data`")
    return Corpus(train=train, test=test, action_of=action_of, style_of=style_of)


def build_recogniser(evaluator_dir: Path, corpus: Corpus, k: int) -> Recogniser:
    from mlct.eval.evaluator import load_evaluator

    evaluator = load_evaluator(evaluator_dir)
    bank = evaluator.embed_motions([r.features for r in corpus.train])
    labels = np.array([corpus.action_of[r.name] for r in corpus.train])
    return Recogniser(evaluator, bank, labels, k)


def real_test_summary(recognise: Recogniser, corpus: Corpus) -> dict | None:
    """The recogniser on the real test motions: the ceiling a generated motion is measured against."""
    if not corpus.test:
        return None
    seen = recognise([r.features for r in corpus.test])
    outcomes = [Outcome(r.name, corpus.action_of[r.name], corpus.style_of.get(r.name, "normal"), 0, s)
                for r, s in zip(corpus.test, seen, strict=True)]
    return {k: v for k, v in summarise(outcomes).items() if k != "per_prompt"}


# ---------------------------------------------------------------- generation
Generate = Callable[[str, float, int], np.ndarray]  # (prompt, seconds, seed) -> (T, F) features


def onnx_generator(models: Path, nfe: int, omega: float, threads: int, understood: bool = True
                   ) -> tuple[Generate, float]:
    """generate(prompt, seconds, seed) -> features through the exported models, and their fps;
    understood: as the product runs them (the manifest's label table), else the prompt's own embedding."""
    from mlct.data.features import joints_to_features
    from mlct.inference.onnx_pipeline import OnnxPipeline

    pipeline = OnnxPipeline(models, threads=threads)

    def generate(prompt: str, seconds: float, seed: int) -> np.ndarray:
        joints = pipeline.generate(prompt, nfe, omega, seconds, seed, understood=understood).joints
        return joints_to_features(joints)

    if understood and pipeline.labels is None:
        raise ValueError(f"{models}/manifest.json has no label table: run `mlct label-table` or use "
                         "--project none")
    return generate, pipeline.fps


# What the denoiser gets for a prompt: "label-table", what ships (mlct.inference.understanding, the
# manifest's table); "none": the prompt's own embedding, as the models ran before the table.
PROJECTIONS = ("label-table", "none")


def run_cases(cases: Iterable, seconds_of: Callable[[str], float], generate: Generate,
              recognise: Callable[[Sequence[np.ndarray]], list[str]], seeds: int,
              progress: str = "") -> list[Outcome]:
    """Generate every case (id, prompt, action, style) with seeds 0..seeds-1 and recognise each motion."""
    from tqdm import tqdm

    cases = list(cases)
    feats, asked = [], []
    for case in tqdm(cases, desc=progress or "generate", unit="prompt", disable=not progress):
        for seed in range(seeds):
            feats.append(generate(case.prompt, seconds_of(case.action), seed))
            asked.append((case, seed))
    seen = recognise(feats)
    return [Outcome(c.id, c.action, c.style, seed, s) for (c, seed), s in zip(asked, seen, strict=True)]


def canonical_cases(actions: Iterable[str]) -> list[PromptCase]:
    """The canonical prompt (mlct.eval.labels.action_prompt) of every label the corpus has."""
    return [PromptCase(f"canonical-{a}", action_prompt(a), a, "normal") for a in sorted(actions)]


def file_sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def measure_row(config: PromptBenchConfig, corpus: Corpus, recognise: Recogniser) -> dict:
    from mlct.eval.report import provenance

    cases = load_prompt_set(config.prompt_set)
    known = set(recognise.bank_labels.tolist())
    unknown = sorted({c.action for c in cases} - known)
    if unknown:
        raise ValueError(
            f"{config.data}: no training motions of {', '.join(unknown)} asked by {config.prompt_set}; "
            "the recogniser cannot recognise them (prepare the full corpus)"
        )
    understood = config.project == "label-table"
    generate, fps = onnx_generator(config.models, config.nfe, config.omega, config.threads, understood)
    seconds = {a: corpus.typical_seconds(a, fps) for a in known}
    prompts = run_cases(cases, seconds.__getitem__, generate, recognise, config.seeds, "prompts")
    canon = run_cases(canonical_cases(known), seconds.__getitem__, generate, recognise, config.seeds,
                      "canonical")
    return {
        "command": config.command,
        "measured": provenance(),
        "models": display_path(config.models),
        "models_manifest_sha256": file_sha256(config.models / "manifest.json"),
        "set": Path(config.prompt_set).stem,
        "set_file": display_path(prompt_set_path(config.prompt_set)),
        "set_sha256": prompt_set_sha256(config.prompt_set),
        "seeds": config.seeds,
        "nfe": config.nfe,
        "omega": config.omega,
        "k": config.k,
        "recogniser": RULE,
        "projection": config.project,
        "evaluator": str(config.evaluator),
        "evaluator_sha256": file_sha256(config.evaluator / "evaluator.pt"),
        "seconds": {a: round(s, 2) for a, s in sorted(seconds.items())},
        "prompts": summarise(prompts),
        "canonical": summarise(canon),
    }


def previous_result(config: PromptBenchConfig) -> tuple[dict[str, dict], dict[str, dict | None]]:
    """With --add, <out>.json's rows and its real-test summaries per recogniser (the rows need them)."""
    js = config.out.with_suffix(".json")
    if not config.add or not js.exists():
        return {}, {}
    try:
        result = json.loads(js.read_text(encoding="utf-8"))
        real = result.get("real_test")
        return dict(result["rows"]), dict(real) if isinstance(real, dict) else {}
    except (json.JSONDecodeError, KeyError, TypeError, AttributeError):
        raise ValueError(f"--add: {js} is not a `bench prompts` result; rerun without --add") from None


def run_prompt_bench(config: PromptBenchConfig) -> list[Path]:
    if config.seeds < 1:
        raise ValueError(f"--seeds must be at least 1, got {config.seeds}")
    rows, real = previous_result(config)  # before any work: a broken file fails fast
    corpus = load_corpus(config.data)
    recognise = build_recogniser(config.evaluator, corpus, config.k)
    row = measure_row(config, corpus, recognise)
    rows[config.row_name()] = row
    real[RULE] = real_test_summary(recognise, corpus)
    result = {"real_test": real, "rows": rows}
    return write_result(result, config.out)


def write_result(result: dict, out: Path) -> list[Path]:
    from mlct.eval.report import write_bench_files

    return write_bench_files(out, result, render_markdown(result))


# ---------------------------------------------------------------- Markdown
def _fmt(summary: dict | None, key: str) -> str:
    if summary is None or key not in summary:
        return "-"
    return f"{summary[key]['share']:.2f}"


def render_markdown(result: dict) -> str:
    rows = result["rows"]
    # the held-out rows close the table: they report, the selection rows above them are for choosing
    names = sorted(rows, key=lambda n: rows[n]["set"] == HELDOUT_SET)
    lines = [
        "# Does the model perform what people type? (`mlct bench prompts`)",
        "",
        "Every prompt of a frozen prompt set (tests/prompts, written blind from the label definitions) "
        "is generated with several seeds at its label's typical length (the median length of the "
        "label's training motions) and recognised from the k nearest real training motions in the "
        "evaluator's motion space, by the rule each row names (Settings): **majority**, the actions bench's "
        "label most of them carry; **labelwise**, the label whose own k nearest are nearest on average, "
        "which can name a label with fewer than k motions (chosen on the real test motions, "
        "docs/RESULTS.md). **share** = "
        "motions recognised as the asked action. **canonical**: the actions bench's prompt of each label "
        "(\"a person <label's first phrasing>\"), the model's own phrasing, for comparison. "
        "The selection set is for choosing among candidates; the held-out set is for reporting only "
        "and is never used to choose anything (its row is the final measurement of a model, not a "
        "guide to the next one).",
        "",
        "| row | set | prompts x seeds | share (95% interval, prompts resampled) | labels >= 0.6 | "
        "canonical share | canonical labels >= 0.5 |",
        "|---|---|---|---|---|---|---|",
    ]
    for n in names:
        r = rows[n]
        p, c = r["prompts"], r["canonical"]
        ci = f" ± {p['ci95']:.3f}" if "ci95" in p else ""
        lines.append(f"| {n} | {r['set']} | {p['n'] // r['seeds']} x {r['seeds']} | **{p['share']:.3f}**{ci} "
                     f"| {labels_at_least(p, 0.6)}/{len(p['per_label'])} | {c['share']:.3f} | "
                     f"{labels_at_least(c, 0.5)}/{len(c['per_label'])} |")
    for rule, real in (result.get("real_test") or {}).items():
        if real:
            lines += ["", f"The {rule} recogniser on the corpus' {real['n']} real test motions: "
                      f"{real['share']:.3f} recognised as their label ({labels_at_least(real, 0.6)}/"
                      f"{len(real['per_label'])} labels with test motions at >= 0.6): the ceiling of the "
                      "share column."]
    lines += ["", "## Settings and provenance", ""]
    for n in names:
        r = rows[n]
        what = (f"models {r['models']} (manifest sha256 {r['models_manifest_sha256'][:12]})" if "models" in r
                else f"run {r['run']}")
        lines.append(
            f"- **{n}**: `{r['command']}`; commit {r['measured']['git_commit'][:12]}"
            f"{' (+ uncommitted changes)' if r['measured'].get('git_dirty') else ''}; {what}; set "
            f"{r['set_file']} (sha256 {r['set_sha256'][:12]}); seeds 0-{r['seeds'] - 1}; NFE {r['nfe']}; "
            f"omega {r['omega']}; {r.get('recogniser', 'majority')} recogniser, k {r['k']}; "
            f"embedding projection {r.get('projection', 'none')}; "
            f"evaluator {r['evaluator']} "
            f"(sha256 {r['evaluator_sha256'][:12]}); measured {r['measured']['created']}."
        )
    lines += _paired_lines(rows, names)
    lines += _label_table(result, names) + _style_table(rows, names) + _confusion_lines(rows, names)
    return "\n".join(lines) + "\n"


def _paired_lines(rows: dict, names: list[str]) -> list[str]:
    """Each row against the first row measured on the same prompts and seeds."""
    out = []
    for n in names:
        same = (rows[n]["set_sha256"], rows[n]["seeds"])
        base = next((m for m in names if (rows[m]["set_sha256"], rows[m]["seeds"]) == same), n)
        a, b = rows[base]["prompts"], rows[n]["prompts"]
        if base != n and "hits_per_prompt" in a and "hits_per_prompt" in b:
            diff, ci = paired_difference(a, b)
            out.append(f"- {n} minus {base}: {diff:+.3f} ± {ci:.3f}")
    if not out:
        return []
    return ["", "## Paired differences", "", "Share of a row minus the share of the first row on the same "
            "prompts and seeds, with the 95% interval of the difference resampling the prompts jointly.", "",
            *out]


def _label_table(result: dict, names: list[str]) -> list[str]:
    rows, reals = result["rows"], {r: v for r, v in (result.get("real_test") or {}).items() if v}
    labels = sorted(
        {a for n in names for a in rows[n]["prompts"]["per_label"]}
        | set(rows[names[0]]["canonical"]["per_label"] if names else [])
    )
    lines = ["", "## Per action label", "", "Share recognised as the asked label: the set's prompts, the "
             "canonical prompt, and the real test motions of the label (the recogniser's ceiling; '-': no "
             "test motion).", ""]
    table = []
    for a in labels:
        secs = next((rows[n]["seconds"][a] for n in names if a in rows[n]["seconds"]), None)
        cells = [a, f"{secs:.2f}" if secs is not None else "-"]
        for n in names:
            cells += [_fmt(rows[n]["prompts"]["per_label"], a), _fmt(rows[n]["canonical"]["per_label"], a)]
        table.append(cells + [_fmt(real["per_label"], a) for real in reals.values()])
    header = ["action", "seconds", *(c for n in names for c in (n, f"{n} canonical"))]
    header += [f"real test, {rule}" for rule in reals]
    return [*lines, *markdown_table(header, table, tight=True).split("\n")]


def _style_table(rows: dict, names: list[str]) -> list[str]:
    styles = sorted({s for n in names for s in rows[n]["prompts"]["per_style"]})
    lines = ["", "## Per asked style", "", "Share of the prompts asking for a style (normal: no style word) "
             "recognised as their action (n = prompts x seeds).", ""]
    table = []
    for s in styles:
        cells = []
        for n in names:
            v = rows[n]["prompts"]["per_style"].get(s)
            cells.append(f"{v['share']:.2f} (n {v['n']})" if v else "-")
        table.append([s, *cells])
    return [*lines, *markdown_table(["style", *names], table, tight=True).split("\n")]


def _confusion_lines(rows: dict, names: list[str]) -> list[str]:
    lines = ["", "## Where the misses go", "", "Per asked label: the labels its missed motions were "
             "recognised as, with counts (of prompts x seeds).", ""]
    for n in names:
        c = rows[n]["prompts"]["confusions"]
        text = "; ".join(f"{a} -> " + ", ".join(f"{b} {k}" for b, k in v.items()) for a, v in c.items())
        lines.append(f"- **{n}**: {text or 'none missed'}")
    return lines


# ---------------------------------------------------------------- command line
def run_args(args: argparse.Namespace) -> list[Path]:
    import torch

    torch.set_num_threads(args.threads)
    command = shlex.join(["mlct", *args.argv])
    return run_prompt_bench(config_from_args(PromptBenchConfig, args, prompt_set=args.set, command=command))


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--set", default="selection", help="prompt set: selection, heldout or a .jsonl path")
    add_config_arguments(p, PromptBenchConfig, skip=("prompt_set", "command", "project"), helps={
        "models": "an exported models folder",
        "name": "the row's name (default: the models folder and the set)",
        "out": "writes <out>.json and <out>.md", "seeds": "seeds 0..N-1 per prompt",
        "k": "neighbours of the kNN recogniser", "threads": "CPU threads for onnxruntime and torch",
        "add": "keep the other rows of <out>.json"})
    p.add_argument(
        "--project", choices=PROJECTIONS, default="label-table",
        help="what the denoiser gets for each prompt: label-table (as shipped: the anchor of the "
        "recognised action and style) or none (the prompt's own embedding)",
    )  # fmt: skip
