"""`mlct bench style-kept`: is the asked style kept?

A motion asked for (action, style) keeps its style when its evaluator embedding is nearest (cosine)
to that style's prototype among the action's own styles (a prototype: the mean embedding of the
(action, style)'s corpus captions). Only actions with two styles or more count. Rows: the real test
motions; generated from each test motion's first caption; generated from the prompts of a frozen set
that name a style (`--set`, held-out by default: measured here, never used to choose); and a
template caption of each of those prompts' labels.
"""

from __future__ import annotations

import argparse
import platform
import time
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from mlct import SHIPPED_MODELS_DIR
from mlct.eval.report import markdown_table, write_bench_files
from mlct.eval.settings import BENCH_NFE, BENCH_OMEGA

SEEDS = 5
Label = tuple[str, str]


@dataclass(frozen=True)
class StyleChoice:
    """The evaluator's style prototypes per action: unit means of each (action, style)'s captions."""

    styles: dict[str, list[str]]  # action -> its styles, sorted
    prototypes: dict[str, np.ndarray]  # action -> (styles, D) unit rows

    @staticmethod
    def build(caption_embeddings: dict[Label, np.ndarray]) -> StyleChoice:
        styles: dict[str, list[str]] = defaultdict(list)
        for action, style in caption_embeddings:
            styles[action].append(style)
        styles = {a: sorted(s) for a, s in styles.items() if len(s) > 1}
        prototypes = {}
        for action, names in styles.items():
            rows = np.stack([_unit(caption_embeddings[(action, s)].mean(0)) for s in names])
            prototypes[action] = rows
        return StyleChoice(styles, prototypes)

    def choose(self, action: str, motion_embeddings: np.ndarray) -> list[str]:
        """The style each motion (rows, evaluator space) is nearest to among `action`'s styles."""
        sims = _unit_rows(motion_embeddings) @ self.prototypes[action].T
        return [self.styles[action][k] for k in sims.argmax(1)]


def _unit(v: np.ndarray) -> np.ndarray:
    return v / max(float(np.linalg.norm(v)), 1e-12)


def _unit_rows(m: np.ndarray) -> np.ndarray:
    return m / np.maximum(np.linalg.norm(m, axis=1, keepdims=True), 1e-12)


def kept_share(choice: StyleChoice, asked: list[Label], embeddings: np.ndarray) -> dict:
    """Share of motions whose chosen style is the asked one, in all and per action (counted actions only)."""
    by_action: dict[str, list[int]] = defaultdict(list)
    for i, (action, _) in enumerate(asked):
        if action in choice.styles:
            by_action[action].append(i)
    per_action, hits, n = {}, 0, 0
    for action, rows in sorted(by_action.items()):
        chosen = choice.choose(action, embeddings[rows])
        kept = sum(c == asked[i][1] for c, i in zip(chosen, rows, strict=True))
        chance = 1 / len(choice.styles[action])
        per_action[action] = {"n": len(rows), "kept": kept / len(rows), "chance": chance}
        hits, n = hits + kept, n + len(rows)
    chance = float(np.mean([1 / len(choice.styles[a]) for a, _ in asked if a in choice.styles])) if n else 0.0
    return {"n": n, "kept": hits / n if n else 0.0, "chance": chance, "per_action": per_action}


SET_NAMES = {"heldout": "held-out", "selection": "selection"}


def run(models: Path, data: Path, evaluator_dir: Path, threads: int, seeds: int = SEEDS,
        prompt_set: str = "heldout") -> dict:
    from mlct.data.corpus import load_split
    from mlct.data.features import joints_to_features
    from mlct.eval.evaluator import load_evaluator
    from mlct.eval.prompt_sets import load_prompt_set
    from mlct.eval.prompts_bench import display_path, load_corpus
    from mlct.inference.onnx_pipeline import OnnxPipeline

    # the prompt set first: a wrong name fails before any generation
    set_name = SET_NAMES.get(prompt_set, Path(prompt_set).stem)
    cases = [c for c in load_prompt_set(prompt_set) if c.style != "normal"]
    corpus = load_corpus(data)
    evaluator = load_evaluator(evaluator_dir)
    # every split's captions: some (action, style) pairs have their few clips in val only
    val = [r for r in load_split(data, "val") if r.name in corpus.action_of]
    everything = corpus.test + corpus.train + val
    label_of = {r.name: (corpus.action_of[r.name], corpus.style_of.get(r.name, "normal")) for r in everything}
    texts: dict[Label, set[str]] = defaultdict(set)
    for r in everything:
        texts[label_of[r.name]].update(r.captions)
    choice = StyleChoice.build({label: evaluator.embed_texts(sorted(t)) for label, t in texts.items()})

    pipe = OnnxPipeline(models, threads=threads)
    rows = {}
    real_asked = [label_of[r.name] for r in corpus.test]
    real = evaluator.embed_motions([r.features for r in corpus.test])
    rows["real test motions"] = kept_share(choice, real_asked, real)

    def generated(jobs: list[tuple[str, float, int]], desc: str) -> np.ndarray:
        """The evaluator's embeddings of a motion generated for each (caption, seconds, seed)."""
        joints = (pipe.generate(c, BENCH_NFE, BENCH_OMEGA, t, s).joints for c, t, s in tqdm(jobs, desc=desc))
        return evaluator.embed_motions([joints_to_features(j) for j in joints])

    def case_jobs(captions: list[str]) -> list[tuple[str, float, int]]:
        """Each case's caption with seeds 0..seeds-1 at its label's typical length."""
        return [(caption, corpus.typical_seconds(c.action, pipe.fps), seed)
                for c, caption in zip(cases, captions, strict=True) for seed in range(seeds)]

    start = time.perf_counter()
    longest = float(pipe.controls["seconds"]["max"])
    jobs = [(r.captions[0], min(len(r.features) / pipe.fps, longest), i) for i, r in enumerate(corpus.test)]
    rows["generated, template captions (each test motion's first)"] = kept_share(
        choice, real_asked, generated(jobs, "template captions"))
    asked = [(c.action, c.style) for c in cases for _ in range(seeds)]
    rows[f"generated, {set_name} prompts naming a style ({len(cases)} x {seeds} seeds)"] = kept_share(
        choice, asked, generated(case_jobs([c.prompt for c in cases]), f"{set_name} prompts naming a style"))
    # the same (action, style) mix, each prompt replaced by a template caption of its label (the
    # first caption of the label's first motion, test split, then train, then val): like for like
    template: dict[Label, str] = {}
    for r in everything:
        template.setdefault(label_of[r.name], r.captions[0])
    captions = [template[(c.action, c.style)] for c in cases]
    name = f"generated, a template caption of each of those prompts' labels ({len(cases)} x {seeds} seeds)"
    rows[name] = kept_share(choice, asked, generated(case_jobs(captions), "their labels' template captions"))
    return {
        "meta": {
            "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "models": pipe.manifest.get("name"),
            "models_dir": display_path(models),
            "prompt_set": prompt_set,
            "evaluator": str(evaluator_dir),
            "nfe": BENCH_NFE,
            "omega": BENCH_OMEGA,
            "machine": f"{platform.machine()}, {threads} onnxruntime threads",
            "generation_s": round(time.perf_counter() - start, 1),
            "styles_per_action": {a: s for a, s in choice.styles.items()},
        },
        "rows": rows,
    }


def markdown(result: dict) -> str:
    m = result["meta"]
    lines = [
        "# Is the asked style kept?",
        "",
        f"`mlct bench style-kept --set {m.get('prompt_set', 'heldout')}` on {m['models']} "
        f"({m.get('models_dir', 'public/models')}), {m['date']}; NFE {m['nfe']}, ω {m['omega']};",
        f"evaluator {m['evaluator']}. A motion keeps its style when the evaluator, choosing among its",
        "action's own styles only, puts it nearest its asked style (each style's prototype: the mean",
        "evaluator embedding of that (action, style)'s corpus captions). Actions with one style are left",
        "out; chance is 1 / the action's styles, averaged. The test split holds mostly actions of 7 styles,",
        "the prompt set every action alike: compare the last two rows (the same labels).",
        "",
        markdown_table(["motions", "n", "style kept", "chance"],
                       [[name, str(row["n"]), f"{row['kept']:.3f}", f"{row['chance']:.3f}"]
                        for name, row in result["rows"].items()]),
        "",
        "Per action (style kept; n):",
        "",
    ]
    names = list(result["rows"])
    actions = sorted({a for row in result["rows"].values() for a in row["per_action"]})
    table = []
    for a in actions:
        cells = []
        for name in names:
            p = result["rows"][name]["per_action"].get(a)
            cells.append(f"{p['kept']:.2f} ({p['n']})" if p else "—")
        table.append([a, str(len(m["styles_per_action"][a])), *cells])
    return "\n".join([*lines, markdown_table(["action", "styles", *names], table)]) + "\n"


def run_args(args: argparse.Namespace) -> list[Path]:
    result = run(Path(args.models), Path(args.data), Path(args.evaluator), args.threads, args.seeds, args.set)
    return write_bench_files(Path(args.out), result, markdown(result))


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--models", default=str(SHIPPED_MODELS_DIR))
    p.add_argument("--data", default="data/bandai-hml")
    p.add_argument("--evaluator", default="runs/evaluator")
    p.add_argument("--out", default="bench/style_kept")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--seeds", type=int, default=SEEDS)
    p.add_argument("--set", default="heldout", help="prompt set: heldout (the report), selection, a .jsonl")
