"""manifest["understanding"]: the label table of mlct.inference.understanding, built from the corpus'
training captions embedded by the shipped text encoder. Part of `mlct export`, and `mlct label-table`
rewrites it into an existing models folder (no retraining: the table depends only on the text
encoder and the captions)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from mlct.inference.understanding import LabelTable, build_table, table_from_manifest, table_to_manifest, unit

UNDERSTANDING_KEY = "understanding"
# Chosen on the selection prompt set (docs/TEXT.md, "The label table"): a margin for "normal" did not
# keep more styles than it lost; below KNOWN_FROM the page says the prompt is far from what it knows
# (the selection prompts' lowest similarity is 0.35; sentences about no motion at all, 0.04-0.25).
STYLE_MARGIN = 0.0
KNOWN_FROM = 0.3
STYLE_WEIGHT = 0.5
# At or above OWN_FROM (the chosen pair's similarity) a prompt is worded like the training captions,
# and the denoiser answers its own embedding better than any anchor: the table reads only 0.78 of
# test captions as their own (action, style) (left for right, normal for active). 0.83 of test
# captions reach 0.8, 0.13 of the selection prompts; 0.8 and 0.85 perform the selection prompts
# equally (0.830 / 0.835), 0.8 costs the test captions less (docs/TEXT.md).
OWN_FROM = 0.8
# The action step: a logistic regression on GRAMMAR_PER_PAIR caption-grammar sentences per (action,
# style) pair (mlct.data.grammar, seed 0), embedded by the shipped text encoder. On the selection
# prompts it puts more prompts on their action than the nearest prototype does (docs/TEXT.md, "The
# action classifier"); C chosen there among 0.3, 1, 3 and 10.
GRAMMAR_PER_PAIR = 200
CLASSIFIER_C = 10.0
# The style step: a logistic regression over the (action, style) pairs on the same sentences; among
# the recognised action's pairs, the highest logit. On the selection prompts naming a style whose
# action is right it names the style 0.925 of the time, the nearest pair prototype 0.806 (docs/TEXT.md,
# "The pair classifier"); C chosen there among 1 and 10.
PAIR_CLASSIFIER_C = 1.0


def training_caption_table(
    models_dir: Path,
    data: Path,
    threads: int = 2,
    evaluator: Path | None = None,
    seeds: int = 8,
    grammar_file: Path | None = None,
) -> tuple[LabelTable, dict | None]:
    """The table from the corpus' training captions; with an evaluator, each pair's anchor chosen by
    generating (mlct_export.anchor_calibration), and how it was chosen."""
    from mlct_export.caption_bank import encode_all, shipped_encoder, training_captions

    captions = training_captions(data)
    bank = encode_all(shipped_encoder(models_dir, threads), captions.texts)
    table = build_table(
        bank,
        captions.texts,
        captions.actions,
        captions.styles,
        STYLE_MARGIN,
        KNOWN_FROM,
        STYLE_WEIGHT,
        OWN_FROM,
    )
    table = with_classifiers(table, models_dir, threads, grammar_file)
    if evaluator is None:
        return table, None
    from mlct.eval.prompts_bench import file_sha256
    from mlct_export import anchor_calibration as ac

    row = {t: i for i, t in enumerate(zip(captions.texts, captions.actions, captions.styles, strict=True))}
    typical = np.stack(
        [bank[row[(c, a, s)]] for (a, s), c in zip(table.groups, table.example_captions, strict=True)]
    )
    table, choices = ac.calibrate(table, typical, models_dir, data, evaluator, seeds=seeds, threads=threads)
    sha = file_sha256(Path(evaluator) / "evaluator.pt")
    return table, ac.calibration_entry(choices, seeds, ac.TOLERANCE, sha)


def grammar_sentences_by_pair(
    table: LabelTable, per_pair: int = GRAMMAR_PER_PAIR, grammar_file: Path | None = None
) -> tuple[list[str], list[int]]:
    """The caption grammar's sentences (the built-in one, or a user's file: docs/CAPTIONS.md) for
    every pair of the table, with the index of their pair; the same draws as stage 2's grammar pool
    (mlct.train.caption_pool)."""
    from mlct.data.grammar import captions, load_grammar

    grammar = load_grammar(grammar_file)
    texts: list[str] = []
    pairs: list[int] = []
    for g, (action, style) in enumerate(table.groups):
        drawn = captions(action, style, per_pair, key=f"{action}|{style}", seed=0, grammar=grammar)
        texts += drawn
        pairs += [g] * len(drawn)
    return texts, pairs


def grammar_sentences(
    table: LabelTable, per_pair: int = GRAMMAR_PER_PAIR, grammar_file: Path | None = None
) -> tuple[list[str], list[str]]:
    """grammar_sentences_by_pair with each sentence's action label."""
    texts, pairs = grammar_sentences_by_pair(table, per_pair, grammar_file)
    return texts, [table.groups[g][0] for g in pairs]


def _logistic_regression(
    x: np.ndarray, y: np.ndarray, classes: int, c: float
) -> tuple[np.ndarray, np.ndarray]:
    """(classes, D) weights and (classes,) bias of a multinomial logistic regression on unit rows."""
    from sklearn.linear_model import LogisticRegression

    clf = LogisticRegression(C=c, max_iter=3000).fit(unit(x), y)
    weights, bias = clf.coef_, clf.intercept_
    if classes == 2:  # sklearn's one row for class 1 against 0: the same logit difference
        weights, bias = np.concatenate([-weights, weights]) / 2, np.concatenate([-bias, bias]) / 2
    return weights.astype(np.float32), bias.astype(np.float64)


def fit_action_classifier(
    table: LabelTable, embeddings: np.ndarray, labels: list[str], c: float = CLASSIFIER_C
) -> LabelTable:
    """The table with a multinomial logistic regression on the unit embeddings as its action step."""
    from dataclasses import replace

    unknown = sorted(set(labels) - set(table.actions))
    if unknown:
        raise ValueError(f"action classifier: sentences name actions the table lacks: {unknown}")
    y = np.array([table.actions.index(a) for a in labels])
    if len(set(y.tolist())) != len(table.actions):
        raise ValueError("action classifier: every action of the table needs sentences")
    weights, bias = _logistic_regression(embeddings, y, len(table.actions), c)
    return replace(table, action_weights=weights, action_bias=bias)


def fit_pair_classifier(
    table: LabelTable, embeddings: np.ndarray, pairs: list[int], c: float = PAIR_CLASSIFIER_C
) -> LabelTable:
    """The table with a multinomial logistic regression over its (action, style) pairs as its style
    step (among the recognised action's pairs, the highest logit)."""
    from dataclasses import replace

    y = np.asarray(pairs)
    if set(y.tolist()) != set(range(len(table.groups))):
        raise ValueError("pair classifier: every (action, style) pair of the table needs sentences")
    weights, bias = _logistic_regression(embeddings, y, len(table.groups), c)
    return replace(table, pair_weights=weights, pair_bias=bias)


def with_classifiers(
    table: LabelTable, models_dir: Path, threads: int = 2, grammar_file: Path | None = None
) -> LabelTable:
    """The table with its action and pair classifiers; as it was (nearest prototypes) when the
    caption grammar does not know the corpus' labels (a user's own: extend the grammar,
    docs/CAPTIONS.md)."""
    from tqdm import tqdm

    from mlct.data.captions import MissingPhrasings
    from mlct_export.caption_bank import shipped_encoder

    try:
        texts, pairs = grammar_sentences_by_pair(table, grammar_file=grammar_file)
    except MissingPhrasings as e:
        print(f"label table: no classifiers ({e}); actions and styles by the nearest prototypes")
        return table
    encode = shipped_encoder(models_dir, threads)
    batches = [texts[s : s + 64] for s in range(0, len(texts), 64)]
    emb = np.concatenate([encode(b) for b in tqdm(batches, desc="grammar sentences", unit="batch")])
    print(f"fitting the action and pair classifiers on {len(texts)} sentences (1-2 min)", flush=True)
    table = fit_action_classifier(table, emb, [table.groups[g][0] for g in pairs])
    return fit_pair_classifier(table, emb, pairs)


def refresh_label_table(
    models_dir: Path,
    data: Path,
    threads: int = 2,
    evaluator: Path | None = None,
    seeds: int = 8,
    classifier_only: bool = False,
    grammar_file: Path | None = None,
) -> Path:
    """Rewrites models_dir/manifest.json with its `understanding` entry rebuilt, other keys kept.
    classifier_only: only the classifiers are fitted again, the prototypes and anchors kept."""
    path = Path(models_dir) / "manifest.json"
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing: export the models first (mlct export)")
    if not classifier_only and evaluator is not None and not (Path(evaluator) / "evaluator.pt").is_file():
        raise FileNotFoundError(f"{evaluator}/evaluator.pt is missing: train it with `mlct train-evaluator`")
    manifest = json.loads(path.read_text(encoding="utf-8"))
    if classifier_only:
        old = manifest.get(UNDERSTANDING_KEY)
        if old is None:
            raise ValueError(f"{path} has no label table to add a classifier to: run `mlct label-table`")
        table = with_classifiers(table_from_manifest(old), Path(models_dir), threads, grammar_file)
        entry = {**old, **table_to_manifest(table)}  # the anchors' calibration record kept
    else:
        table, calibration = training_caption_table(
            Path(models_dir), Path(data), threads, evaluator, seeds, grammar_file
        )
        entry = table_to_manifest(table)
        if calibration is not None:
            entry["calibration"] = calibration
    manifest[UNDERSTANDING_KEY] = entry
    path.write_text(json.dumps(manifest, indent=2) + "\n", encoding="utf-8")
    kb = len(json.dumps(entry)) / 1024
    print(
        f"wrote {path}: {len(table.actions)} actions, {len(table.groups)} (action, style) pairs, {kb:.0f} kB"
    )
    return path


def _label_table(args: argparse.Namespace) -> int:
    evaluator = None if args.evaluator in ("", "none") else Path(args.evaluator)
    grammar = Path(args.grammar) if args.grammar else None
    refresh_label_table(
        Path(args.models), Path(args.data), args.threads, evaluator, args.seeds, args.classifier_only, grammar
    )
    return 0


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "label-table",
        help="rebuild the manifest's label table (what the model understood of a prompt)",
        description="Embeds the corpus' training captions with the models folder's own text encoder "
        "and writes the action and (action, style) prototypes and anchors into its manifest.json. "
        "See docs/TEXT.md.",
    )
    p.add_argument("--models", default="public/models", help="the exported models folder")
    p.add_argument("--data", default="data/bandai-hml", help="the corpus the models were trained on")
    p.add_argument(
        "--evaluator",
        default="runs/evaluator",
        help="choose each pair's anchor by generating and recognising (mlct train-evaluator); 'none': "
        f"every anchor {STYLE_WEIGHT:g} of the way from the action's prototype to the pair's",
    )
    p.add_argument("--seeds", type=int, default=8, help="motions per candidate anchor")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument(
        "--classifier-only",
        action="store_true",
        help="fit only the action and pair classifiers again (caption grammar), keeping the prototypes "
        "and anchors",
    )
    p.add_argument(
        "--grammar",
        default="",
        help="a caption grammar file (JSON or YAML, docs/CAPTIONS.md) for the classifiers; "
        "default: the built-in one",
    )
    p.set_defaults(func=_label_table)
