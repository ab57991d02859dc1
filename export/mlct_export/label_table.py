"""manifest["understanding"]: the label table of mlct.inference.understanding, built from the corpus'
training captions embedded by the shipped text encoder. Part of `mlct export`, and `mlct label-table`
rewrites it into an existing models folder (no retraining: the table depends only on the text
encoder and the captions)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from mlct.inference.understanding import LabelTable, build_table, table_to_manifest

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


def training_caption_table(
    models_dir: Path, data: Path, threads: int = 2, evaluator: Path | None = None, seeds: int = 8
) -> tuple[LabelTable, dict | None]:
    """The table from the corpus' training captions; with an evaluator, each pair's anchor chosen by
    generating (mlct_export.anchor_calibration), and how it was chosen."""
    from mlct.eval import encoders_bench as eb

    captions = eb.training_captions(data)
    bank = eb.encode_all(eb.shipped_encoder(models_dir, threads).encode, captions.texts)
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


def refresh_label_table(
    models_dir: Path, data: Path, threads: int = 2, evaluator: Path | None = None, seeds: int = 8
) -> Path:
    """Rewrites models_dir/manifest.json with its `understanding` entry rebuilt, other keys kept."""
    path = Path(models_dir) / "manifest.json"
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing: export the models first (mlct export)")
    if evaluator is not None and not (Path(evaluator) / "evaluator.pt").is_file():
        raise FileNotFoundError(f"{evaluator}/evaluator.pt is missing: train it with `mlct train-evaluator`")
    table, calibration = training_caption_table(Path(models_dir), Path(data), threads, evaluator, seeds)
    manifest = json.loads(path.read_text(encoding="utf-8"))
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
    refresh_label_table(Path(args.models), Path(args.data), args.threads, evaluator, args.seeds)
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
    p.set_defaults(func=_label_table)
