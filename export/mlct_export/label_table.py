"""manifest["understanding"]: the label table of mlct.inference.understanding, built from the corpus'
training captions embedded by the shipped text encoder. Part of `mlct export`, and `mlct label-table`
rewrites it into an existing models folder (no retraining: the table depends only on the text
encoder and the captions)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from mlct.inference.understanding import LabelTable, build_table, table_to_manifest

UNDERSTANDING_KEY = "understanding"
# Chosen on the selection prompt set (docs/TEXT.md, "The label table"): a margin for "normal" did not
# keep more styles than it lost; below KNOWN_FROM the page says the prompt is far from what it knows.
STYLE_MARGIN = 0.0
KNOWN_FROM = 0.45
STYLE_WEIGHT = 0.5


def training_caption_table(models_dir: Path, data: Path, threads: int = 2) -> LabelTable:
    from mlct.eval import encoders_bench as eb

    captions = eb.training_captions(data)
    bank = eb.encode_all(eb.shipped_encoder(models_dir, threads).encode, captions.texts)
    return build_table(
        bank, captions.texts, captions.actions, captions.styles, STYLE_MARGIN, KNOWN_FROM, STYLE_WEIGHT
    )


def refresh_label_table(models_dir: Path, data: Path, threads: int = 2) -> Path:
    """Rewrites models_dir/manifest.json with its `understanding` entry rebuilt, other keys kept."""
    path = Path(models_dir) / "manifest.json"
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing: export the models first (mlct export)")
    manifest = json.loads(path.read_text(encoding="utf-8"))
    table = training_caption_table(Path(models_dir), Path(data), threads)
    manifest[UNDERSTANDING_KEY] = table_to_manifest(table)
    path.write_text(json.dumps(manifest, indent=2) + "\n", encoding="utf-8")
    kb = len(json.dumps(manifest[UNDERSTANDING_KEY])) / 1024
    print(
        f"wrote {path}: {len(table.actions)} actions, {len(table.groups)} (action, style) pairs, {kb:.0f} kB"
    )
    return path


def _label_table(args: argparse.Namespace) -> int:
    refresh_label_table(Path(args.models), Path(args.data), args.threads)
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
    p.add_argument("--threads", type=int, default=2)
    p.set_defaults(func=_label_table)
