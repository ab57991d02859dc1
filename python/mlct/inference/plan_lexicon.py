"""The planner's lexicon (public/models/plan_lexicon.json), built once at export time and read by both
mlct.inference.plan and web/src/text/plan.ts: so both languages decide from the same data.

It joins three sources:
- every English verb with its -ing and -s forms, from lemminflect's inflection table (a package that
  ships its data; only this builder needs it, the planners read the JSON);
- the planner's vocabulary (mlct/data/plan_vocabulary.json): the words that name each trained action,
  the words that only carry a sentence, the style words;
- the label phrasings (built-in and a user's --phrasings file): each phrasing's verb is added to its
  action, so a user's own label ("forward-jumps: [jumps forward]") is known by its verb;
and, measured on the corpus, each action's typical length (the median length of its training
motions) and, from the manifest's label table, which styles each action has.

`mlct plan --rebuild-lexicon` writes the file and lists it in the manifest (`plan`: file, bytes, sha256).
"""

from __future__ import annotations

import csv
import gzip
import hashlib
import json
import math
from pathlib import Path

from mlct.data.captions import Phrasings, load_phrasings

VOCABULARY_FILE = Path(__file__).resolve().parents[1] / "data" / "plan_vocabulary.json"
LEXICON_NAME = "plan_lexicon.json"
FORMAT = 1


def english_verbs() -> list[str]:
    """'lemma ing-form s-form' for every lowercase English verb lemminflect knows, '+' appended when
    the lemma is also a noun (a noun right after 'to' is a destination, not a verb)."""
    import lemminflect

    res = Path(lemminflect.__file__).with_name("resources")
    nouns: set[str] = set()
    verbs: dict[str, tuple[str, str]] = {}
    with gzip.open(res / "infl_lu.csv.gz", "rt", encoding="utf-8") as f:
        for row in csv.reader(f):
            lemma, pos = row[0], row[1]
            if not lemma.isascii() or not lemma.replace("-", "").isalpha() or lemma != lemma.lower():
                continue
            if pos == "noun":
                nouns.add(lemma)
            elif pos == "verb" and len(row) >= 6 and lemma not in verbs:
                ing, s = row[4] or f"{lemma}ing", row[5] or f"{lemma}s"
                verbs[lemma] = (ing.split("/")[0], s.split("/")[0])
    return [f"{v} {ing} {s}{' +' if v in nouns else ''}" for v, (ing, s) in sorted(verbs.items())]


def _phrasing_words(phrasing: str, light: set[str], forms: dict[str, str]) -> tuple[str | None, str | None]:
    """(verb lemma, noun) that a phrasing such as 'walks forward' or 'takes a bow' names."""
    words = [w for w in phrasing.lower().replace(",", " ").split() if w not in ("a", "an", "the")]
    if not words:
        return None, None
    verb = forms.get(words[0], words[0])
    if verb in light and len(words) > 1:
        return None, words[1]
    return verb, None


def typical_seconds(data: Path, actions: list[str]) -> dict[str, float]:
    """Each action's median training length in seconds (0.1 s), from the corpus' labels.json."""
    from mlct.data.skeleton import FPS
    from mlct.eval.pairs_bench import typical_lengths

    return {a: math.floor(n / FPS * 10 + 0.5) / 10 for a, n in typical_lengths(data, actions).items()}


def styles_of(manifest: dict) -> dict[str, list[str]]:
    """action -> its styles, from the label table's (action, style) pairs."""
    groups = manifest.get("understanding", {}).get("groups")
    if not groups:
        raise ValueError("the manifest has no label table (understanding.groups): run `mlct label-table`")
    out: dict[str, list[str]] = {}
    for g in groups:
        out.setdefault(g["action"], []).append(g["style"])
    return out


def build_lexicon(
    phrasings: Phrasings,
    styles: dict[str, list[str]],
    seconds: dict[str, float],
    vocabulary: dict | None = None,
    verbs: list[str] | None = None,
) -> dict:
    """The lexicon as a dict: the vocabulary, extended by the phrasings' verbs, for the labels of
    `styles` (the label table's actions; an action the vocabulary lacks gets its phrasings' words)."""
    vocab = json.loads(VOCABULARY_FILE.read_text(encoding="utf-8")) if vocabulary is None else vocabulary
    verbs = english_verbs() if verbs is None else verbs
    forms: dict[str, str] = {}
    for line in verbs:
        lemma, ing, s = line.split()[:3]
        for form in (lemma, ing, s):
            forms.setdefault(form, lemma)
    light = set(vocab["light"])
    actions: dict[str, dict] = {}
    for action in styles:
        entry = {k: list(v) for k, v in vocab["actions"].get(action, {"verbs": [], "nouns": []}).items()}
        for phrasing in phrasings.actions.get(action, []):
            verb, noun = _phrasing_words(phrasing, light, forms)
            if (
                verb
                and verb not in entry["verbs"]
                and (verb in forms.values() or action not in vocab["actions"])
            ):
                entry["verbs"].append(verb)
            if noun and noun not in entry["nouns"] and action not in vocab["actions"]:
                entry["nouns"].append(noun)
        if not entry["verbs"] and not entry["nouns"]:
            raise ValueError(f"action {action!r} has no phrasings and no vocabulary entry: give it phrasings")
        actions[action] = entry
    missing = [a for a in actions if a not in seconds]
    if missing:
        raise ValueError(f"no training motions of {', '.join(missing)}: their typical length is unknown")
    vocab = {k: v for k, v in vocab.items() if k not in ("about", "actions")}
    return {
        "format": FORMAT,
        "about": "mlct plan's lexicon: written by `mlct plan --rebuild-lexicon`; see docs/PLAN.md",
        "verbs": verbs,
        "actions": actions,
        "styles_of": styles,
        "typical_seconds": {a: seconds[a] for a in actions},
        **vocab,
    }


def write_lexicon(models: Path, data: Path, phrasings_file: Path | None = None) -> Path:
    """Build the lexicon for the models folder's label table and corpus, write it beside the manifest
    and list it there (the one place both languages find it)."""
    manifest_path = models / "manifest.json"
    manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
    styles = styles_of(manifest)
    lexicon = build_lexicon(load_phrasings(phrasings_file), styles, typical_seconds(data, list(styles)))
    out = models / LEXICON_NAME
    text = json.dumps(lexicon, separators=(",", ":")) + "\n"
    out.write_text(text, encoding="utf-8")
    raw = text.encode("utf-8")
    manifest["plan"] = {"file": LEXICON_NAME, "bytes": len(raw), "sha256": hashlib.sha256(raw).hexdigest()}
    manifest_path.write_text(json.dumps(manifest, indent=2) + "\n", encoding="utf-8")
    return out


def read_lexicon(models: Path) -> dict:
    """The lexicon the manifest lists, checked against its sha256; one-line errors."""
    manifest = json.loads((models / "manifest.json").read_text(encoding="utf-8"))
    entry = manifest.get("plan")
    if not entry:
        raise ValueError(
            f"{models / 'manifest.json'} lists no plan lexicon: run `mlct plan --rebuild-lexicon`"
        )
    raw = (models / entry["file"]).read_bytes()
    if hashlib.sha256(raw).hexdigest() != entry["sha256"]:
        raise ValueError(f"{models / entry['file']} does not match the manifest's sha256: rebuild it")
    lexicon = json.loads(raw)
    if lexicon.get("format") != FORMAT:
        raise ValueError(f"{models / entry['file']}: format {lexicon.get('format')}, expected {FORMAT}")
    return lexicon
