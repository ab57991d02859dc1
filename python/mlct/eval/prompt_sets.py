"""The frozen prompt sets under tests/prompts: prompts as people type them, each with the Bandai
(action, style) it asks for. `heldout` is the final test and is never used to choose anything;
`selection` is for choosing among candidate models. See tests/prompts/README.md for the rules.

The sets were written without looking at the training captions, so they measure whether the text side
follows new wording rather than whether it remembers its own phrasings.
"""

from __future__ import annotations

import hashlib
import json
import re
from dataclasses import dataclass
from pathlib import Path

PROMPT_DIR = Path(__file__).resolve().parents[3] / "tests" / "prompts"
SET_NAMES = ("heldout", "selection")
KEYS = ("id", "prompt", "action", "style")

ACTIONS: tuple[str, ...] = (
    "walk", "walk-back", "walk-left", "walk-right", "walk-turn-left", "walk-turn-right", "run", "dash",
    "bow", "bye", "byebye", "guide", "respond", "call", "punch", "kick", "slash", "dance-short",
    "wave-both-hands", "wave-left-hand", "wave-right-hand",
    "raise-up-both-hands", "raise-up-left-hand", "raise-up-right-hand",
)  # fmt: skip

# The style names as the two Bandai datasets spell them in their clip names.
DATASET1_STYLES = (
    "normal", "happy", "sad", "angry", "proud", "not-confident", "masculinity", "feminine", "childish",
    "old", "tired", "active", "musical", "giant", "chimpira",
)  # fmt: skip
DATASET2_STYLES = ("normal", "active", "elderly", "exhausted", "feminine", "masculine", "youthful")

_DATASET1_ACTIONS = ("walk-back", "walk-left", "walk-right", "dash", "bow", "bye", "byebye", "guide")
_DATASET2_ACTIONS = (
    "walk-turn-left", "walk-turn-right", "wave-both-hands", "wave-left-hand", "wave-right-hand",
    "raise-up-both-hands", "raise-up-left-hand", "raise-up-right-hand",
)  # fmt: skip
_NORMAL_ONLY = ("respond", "call", "punch", "kick", "slash", "dance-short")
_BOTH_DATASETS = ("walk", "run")

# (action, style) pairs that have clips in the Bandai data, read off the clip names
# dataset-{1,2}_{action}_{style}_{id}.bvh; a prompt may only ask for one of these.
STYLES_OF: dict[str, tuple[str, ...]] = {
    **{a: DATASET1_STYLES for a in _DATASET1_ACTIONS},
    **{a: DATASET2_STYLES for a in _DATASET2_ACTIONS},
    **{a: ("normal",) for a in _NORMAL_ONLY},
    **{a: tuple(dict.fromkeys(DATASET1_STYLES + DATASET2_STYLES)) for a in _BOTH_DATASETS},
}
assert set(STYLES_OF) == set(ACTIONS)


@dataclass(frozen=True)
class PromptCase:
    id: str
    prompt: str
    action: str
    style: str


def prompt_key(prompt: str) -> str:
    """The form two prompts are compared in: case, punctuation and spacing do not make a new prompt."""
    return " ".join(re.sub(r"[^\w\s]", " ", prompt.lower()).split())


def prompt_set_path(name_or_path: str | Path) -> Path:
    """A bare name ('heldout', 'selection', 'heldout-v2') is a file in tests/prompts; anything else
    is a path."""
    text = str(name_or_path)
    if isinstance(name_or_path, str) and re.fullmatch(r"[\w-]+", text):
        return PROMPT_DIR / f"{text}.jsonl"
    return Path(name_or_path)


def prompt_set_sha256(name_or_path: str | Path) -> str:
    """The sha256 of the set's file as stored, so a report can name exactly which prompts it used."""
    return hashlib.sha256(_existing(prompt_set_path(name_or_path)).read_bytes()).hexdigest()


def load_prompt_set(name_or_path: str | Path) -> list[PromptCase]:
    """The cases of a JSON-lines prompt set, in file order; blank lines are skipped."""
    path = _existing(prompt_set_path(name_or_path))
    cases: list[PromptCase] = []
    first_line_of: dict[str, int] = {}
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        if not line.strip():
            continue
        case = _parse_line(line, f"{path}:{number}")
        if case.id in first_line_of:
            raise ValueError(f"{path}:{number}: duplicate id '{case.id}' (first on line "
                             f"{first_line_of[case.id]}); give every prompt its own id")
        first_line_of[case.id] = number
        cases.append(case)
    if not cases:
        raise ValueError(f"{path}: no prompts; write one JSON object per line with keys {', '.join(KEYS)}")
    return cases


def _existing(path: Path) -> Path:
    if not path.is_file():
        raise FileNotFoundError(f"prompt set {path} does not exist; name one of {', '.join(SET_NAMES)} "
                                "or give the path of a .jsonl file")
    return path


def _parse_line(line: str, where: str) -> PromptCase:
    try:
        row = json.loads(line)
    except json.JSONDecodeError as e:
        raise ValueError(f"{where}: not valid JSON ({e.msg}); write one JSON object per line") from None
    if not isinstance(row, dict):
        raise ValueError(f"{where}: expected a JSON object with keys {', '.join(KEYS)}")
    unknown = [k for k in row if k not in KEYS]
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {', '.join(unknown)}; the keys are {', '.join(KEYS)}")
    missing = [k for k in KEYS if k not in row]
    if missing:
        raise ValueError(f"{where}: missing key(s) {', '.join(missing)}; every line needs {', '.join(KEYS)}")
    for key in KEYS:
        if not isinstance(row[key], str) or not row[key].strip():
            raise ValueError(f"{where}: '{key}' must be a non-empty string")
    _check_label(row["action"], row["style"], where)
    return PromptCase(**row)


def _check_label(action: str, style: str, where: str) -> None:
    if action not in STYLES_OF:
        raise ValueError(f"{where}: unknown action '{action}'; use one of: {', '.join(ACTIONS)}")
    if style not in STYLES_OF[action]:
        raise ValueError(f"{where}: action '{action}' has no '{style}' clips in the Bandai data; "
                         f"use one of: {', '.join(STYLES_OF[action])}")
