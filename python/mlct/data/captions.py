"""Captions written from action and style labels (the Bandai clips have labels, not sentences).

Each action has several phrasings of what the body does and each style several phrasings of
how; a caption joins a subject, an action phrase and a style phrase in one of a few sentence
shapes. Captions are deterministic for a (clip id, seed) pair.

The phrasings are data: the built-in ones, for the Bandai Namco labels, are `phrasings.json`
beside this module; a user file (`mlct prepare-data --phrasings FILE`, JSON or YAML) adds more
and may reword built-in ones (an entry replaces the built-in entry of the same name):

    actions:                  # action label -> what the body does, said after the subject
      forward-jumps: [jumps forward, leaps ahead with both feet, hops forward]
      sit-down: [sits down, takes a seat]
    styles:                   # style label -> manner words, said after the action or before it
      sleepy: [sleepily, drowsily, as if half asleep]
      heavy:                  # or both kinds the built-in styles have:
        how: [heavily, with heavy steps]   #   manner words
        who: [heavy, big]                  #   adjectives for the subject ("a heavy person ...")

Every phrasing is a string without '#' (the HumanML3D text format's separator); "" in a style's
list means "say no manner word" and is one of the choices. A clip whose label file gives
captions uses those and needs no phrasings.
"""

from __future__ import annotations

import hashlib
import json
import random
import re
from dataclasses import dataclass, field
from pathlib import Path

import yaml

BUILTIN_FILE = Path(__file__).with_name("phrasings.json")
USER_KEYS = ("actions", "styles")


@dataclass(frozen=True)
class Phrasings:
    """Who (subjects), what (actions) and how (styles: 'how' manner words, 'who' adjectives)."""

    subjects: tuple[str, ...]
    actions: dict[str, list[str]] = field(default_factory=dict)
    styles: dict[str, dict[str, list[str]]] = field(default_factory=dict)
    source: str = "built-in"

    def merged(self, other: Phrasings) -> Phrasings:
        return Phrasings(
            self.subjects,
            {**self.actions, **other.actions},
            {**self.styles, **other.styles},
            f"{self.source} + {other.source}",
        )


class MissingPhrasings(ValueError):
    """A label that needs generated captions has no phrasings."""


def _strings(value: object, where: str, path: Path, allow_empty: bool = False) -> list[str]:
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise ValueError(f"{path}: {where} must be a non-empty list of strings")
    for v in value:
        if "#" in v or "\n" in v:
            raise ValueError(f"{path}: {where} has {v!r}: phrasings cannot contain '#' or a line break")
        if not v.strip() and not allow_empty:
            raise ValueError(f"{path}: {where} has an empty phrasing")
    return [v.strip() for v in value]


def _style(value: object, name: str, path: Path) -> dict[str, list[str]]:
    if isinstance(value, list):
        return {"how": _strings(value, f"styles.{name}", path, allow_empty=True), "who": [""]}
    if not isinstance(value, dict) or set(value) - {"how", "who"} or "how" not in value:
        raise ValueError(
            f"{path}: styles.{name} must be a list of manner words or {{how: [...], who: [...]}}"
        )
    return {
        "how": _strings(value["how"], f"styles.{name}.how", path, allow_empty=True),
        "who": _strings(value.get("who", [""]), f"styles.{name}.who", path, allow_empty=True),
    }


def read_data_file(path: Path, what: str) -> object:
    """A JSON or YAML file's content (by its suffix); a missing, undecodable or malformed file is a
    one-line error naming the file (`what` names the kind of file, e.g. "phrasings")."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: no such {what} file") from None
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not UTF-8 text") from None
    try:
        return json.loads(text) if path.suffix.lower() == ".json" else yaml.safe_load(text)
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: not valid JSON (line {e.lineno}: {e.msg})") from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        at = f"line {mark.line + 1}: " if mark else ""
        raise ValueError(f"{path}: not valid YAML ({at}{getattr(e, 'problem', None) or e})") from None


def _read_mapping(path: Path) -> dict:
    data = read_data_file(path, "phrasings")
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping with keys {' and '.join(USER_KEYS)}")
    return data


def read_phrasings(path: Path) -> Phrasings:
    """A user phrasings file (format in the module docstring); raises a one-line ValueError."""
    path = Path(path)
    if path.suffix.lower() not in (".json", ".yaml", ".yml"):
        raise ValueError(f"{path}: phrasings must be a .json, .yaml or .yml file")
    data = _read_mapping(path)
    unknown = sorted(set(data) - set(USER_KEYS) - {"about"})
    if unknown:
        raise ValueError(f"{path}: unknown key(s) {', '.join(unknown)}; the keys are {', '.join(USER_KEYS)}")
    actions, styles = data.get("actions") or {}, data.get("styles") or {}
    if not isinstance(actions, dict) or not isinstance(styles, dict):
        raise ValueError(f"{path}: actions and styles must each map a label to its phrasings")
    return Phrasings(
        subjects=(),
        actions={str(a): _strings(v, f"actions.{a}", path) for a, v in actions.items()},
        styles={str(s): _style(v, str(s), path) for s, v in styles.items()},
        source=str(path),
    )


def _builtin() -> Phrasings:
    d = json.loads(BUILTIN_FILE.read_text(encoding="utf-8"))
    return Phrasings(tuple(d["subjects"]), d["actions"], d["styles"])


BUILTIN = _builtin()
# the built-in tables, for the benches and the gallery that name Bandai labels
ACTIONS = BUILTIN.actions
STYLES = BUILTIN.styles
SUBJECTS = list(BUILTIN.subjects)


def load_phrasings(path: Path | None) -> Phrasings:
    """The built-in phrasings, with a user file's on top when one is given."""
    return BUILTIN.merged(read_phrasings(path)) if path else BUILTIN


_SIDE = re.compile(r"(?<![A-Za-z])(left|right)(?![A-Za-z])", re.IGNORECASE)


def swap_left_right(text: str) -> str:
    """'waves the Left hand' -> 'waves the Right hand': what a mirrored motion's words become
    (HumanML3D swaps them the same way); works on labels too ('walk-turn-left')."""

    def swap(m: re.Match) -> str:
        word = "right" if m.group(0).lower() == "left" else "left"
        return word.capitalize() if m.group(0)[0].isupper() else word

    return _SIDE.sub(swap, text)


def mirror_action(action: str) -> str:
    return swap_left_right(action)


def _article(subject: str, adjective: str) -> str:
    noun = subject.split(" ", 1)[1] if " " in subject else "person"
    art = "an" if adjective[0] in "aeiou" else "a"
    return f"{art} {adjective} {noun}" if subject != "someone" else f"{art} {adjective} person"


def caption(action: str, style: str, rng: random.Random, phrasings: Phrasings = BUILTIN) -> str:
    """One sentence for (action, style), e.g. 'a tired person waves the right hand slowly.'"""
    if action not in phrasings.actions:
        raise MissingPhrasings(f"no phrasings for action {action!r} ({phrasings.source})")
    if style not in phrasings.styles:
        raise MissingPhrasings(f"no phrasings for style {style!r} ({phrasings.source})")
    # the order of the draws is part of every caption: keep it
    subject = rng.choice(phrasings.subjects)
    act = rng.choice(phrasings.actions[action])
    how = rng.choice(phrasings.styles[style]["how"])
    who = rng.choice(phrasings.styles[style]["who"])
    shape = rng.randrange(3)
    if shape == 0 or (shape == 1 and not who):
        text = f"{subject} {act} {how}".strip()
    elif shape == 1:
        text = f"{_article(subject, who)} {act}"
    else:
        text = f"{how}, {subject} {act}" if how else f"{subject} {act}"
    return text[0].upper() + text[1:] + "."


def captions_for(
    clip_id: str, action: str, style: str, count: int, seed: int, phrasings: Phrasings = BUILTIN
) -> list[str]:
    """`count` distinct-where-possible captions, deterministic for (clip_id, seed)."""
    digest = hashlib.sha256(f"{seed}:{clip_id}".encode()).digest()
    rng = random.Random(int.from_bytes(digest[:8], "little"))
    out: list[str] = []
    for _ in range(count * 10):
        c = caption(action, style, rng, phrasings)
        if c not in out:
            out.append(c)
        if len(out) == count:
            break
    return out


def pos_tokens(text: str) -> str:
    """HumanML3D's 'word/POS' token field. Our vocabulary is closed, so a small tag table is
    enough for Guo et al.'s word-vector loaders; unknown words get OTHER."""
    tags = {
        "a": "DET",
        "an": "DET",
        "the": "DET",
        "person": "NOUN",
        "man": "NOUN",
        "woman": "NOUN",
        "figure": "NOUN",
        "someone": "PRON",
        "hand": "NOUN",
        "hands": "NOUN",
        "arm": "NOUN",
        "arms": "NOUN",
        "left": "ADJ",
        "right": "ADJ",
        "both": "DET",
        "forward": "ADV",
        "backwards": "ADV",
        "and": "CCONJ",
        "with": "ADP",
        "to": "ADP",
        "in": "ADP",
        "like": "ADP",
    }
    words = [w.strip(".,").lower() for w in text.split()]
    out = []
    for w in words:
        tag = tags.get(w) or (
            "VERB" if w.endswith("s") and w not in ("as",) else "ADV" if w.endswith("ly") else "OTHER"
        )
        out.append(f"{w}/{tag}")
    return " ".join(out)
