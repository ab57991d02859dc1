"""`mlct plan "PROMPT"`: the prompt as the plan the generator follows, printed as JSON: ordered
segments (text, action, style, seconds, start, known, layer, unknown words) and every word the
model cannot perform. `mlct plan --rebuild-lexicon` rewrites the lexicon it reads (see
mlct.inference.plan_lexicon), e.g. after a --phrasings file adds labels of your own."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from mlct import SHIPPED_MODELS_DIR


def _plan(args: argparse.Namespace) -> int:
    from mlct.inference.plan import lexicon_of, plan
    from mlct.inference.plan_lexicon import read_lexicon, write_lexicon

    models = Path(args.models)
    if args.rebuild_lexicon:
        path = write_lexicon(models, Path(args.data), Path(args.phrasings) if args.phrasings else None)
        print(f"wrote {path} (listed in {models / 'manifest.json'})")
        if args.prompt is None:
            return 0
    if args.prompt is None:
        raise ValueError('give a prompt, e.g. mlct plan "a person walks forward and then waves"')
    print(json.dumps(plan(args.prompt, lexicon_of(read_lexicon(models))), indent=2, ensure_ascii=False))
    return 0


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "plan",
        help="a prompt as ordered segments (actions, layers, seconds) and the words the model cannot do",
        description="Prints the plan as JSON. See docs/PLAN.md.",
    )
    p.add_argument("prompt", nargs="?", help="the prompt, in quotes")
    p.add_argument(
        "--models", default=str(SHIPPED_MODELS_DIR), help="the models folder (its manifest lists the lexicon)"
    )
    p.add_argument(
        "--rebuild-lexicon",
        action="store_true",
        help="rewrite the models folder's plan lexicon from the vocabulary, the phrasings and the corpus",
    )
    p.add_argument(
        "--data", default="data/bandai-hml", help="with --rebuild-lexicon: the corpus (typical lengths)"
    )
    p.add_argument(
        "--phrasings", help="with --rebuild-lexicon: a .json/.yaml of phrasings for labels of your own"
    )
    p.set_defaults(func=_plan)
