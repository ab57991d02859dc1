"""tests/vectors/plan.json: the plans Python makes of every prompt of the plan sets, the two
single-action sets and a few edge cases, which tests/web/plan.test.ts replays through
web/src/text/plan.ts with the same shipped lexicon. `python -m mlct_export.plan_vectors`."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from mlct.eval.plan_bench import read_jsonl
from mlct.eval.prompt_sets import load_prompt_set
from mlct.inference.plan import lexicon_of, plan
from mlct.inference.plan_lexicon import read_lexicon

SETS = ("oov", "compositional", "plan-dev-oov", "plan-dev-compositional")
EDGE = (
    "", "   ", "!!!", "hello", "a constructor walks", "Walk.", "WALK FORWARD, THEN WAVE!",
    "a person’s right hand waves", "walk for 3s then run for 2.5 s",
    "walk for 50 seconds, then run for 30 seconds", "walk, run, dash, walk, run, dash, walk, run, dash, bow",
    "kick 20 times", "while walking, waves the left hand",
    "naïve café-goer waves 👋", "someone runs, then stops!", "a person does nothing at all",
)  # fmt: skip


def prompts() -> list[str]:
    out = [r["prompt"] for name in SETS for r in read_jsonl(name)]
    out += [c.prompt for name in ("heldout", "selection") for c in load_prompt_set(name)]
    return list(dict.fromkeys([*out, *EDGE]))


def write(models: Path, out: Path) -> Path:
    lexicon_raw = read_lexicon(models)
    lexicon = lexicon_of(lexicon_raw)
    manifest = json.loads((models / "manifest.json").read_text(encoding="utf-8"))
    cases = [plan(p, lexicon) for p in prompts()]
    meta = {"generator": "mlct_export.plan_vectors", "lexicon_sha256": manifest["plan"]["sha256"]}
    out.write_text(json.dumps({"meta": meta, "plans": cases}, ensure_ascii=False) + "\n", encoding="utf-8")
    return out


if __name__ == "__main__":
    models = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("public/models")
    print(f"wrote {write(models, Path('tests/vectors/plan.json'))}")
