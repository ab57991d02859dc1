"""Timeline files and text boxes -> segments (mlct.inference.timeline.Segment).

Three spellings: a JSON or YAML list of {prompt, seconds, seed?, nfe?, omega?}, or plain text with
one `prompt | seconds` per line (blank lines and lines starting with # are skipped). Every problem
is one ValueError naming the file (or box) and the line or item.
"""

from __future__ import annotations

import json
from pathlib import Path

import yaml

from mlct.inference.timeline import Segment, check_segments

FIELDS = ("prompt", "seconds", "seed", "nfe", "omega")
TEXT_HINT = "write one `prompt | seconds` per line, e.g. `a person walks forward | 4`"


def parse_lines(text: str, source: str) -> list[Segment]:
    segments = []
    for number, line in enumerate(text.splitlines(), 1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        prompt, bar, seconds = line.rpartition("|")
        try:
            value = float(seconds)
        except ValueError:
            value = None
        if not bar or value is None:
            raise ValueError(
                f"{source} line {number}: {line.strip()!r} is not `prompt | seconds`; {TEXT_HINT}"
            )
        segments.append(Segment(prompt.strip(), value))
    return segments


def _number(item: dict, key: str, kind: type, where: str) -> object:
    value = item.get(key)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or (kind is int and value != int(value)):
        raise ValueError(
            f"{where}: {key} must be {'a whole number' if kind is int else 'a number'}, got {value!r}"
        )
    return kind(value)


def parse_items(items: object, source: str) -> list[Segment]:
    if not isinstance(items, list):
        raise ValueError(
            f"{source}: a timeline is a list of {{prompt, seconds, ...}} items, got {type(items).__name__}"
        )
    segments = []
    for k, item in enumerate(items, 1):
        where = f"{source} item {k}"
        if not isinstance(item, dict) or "prompt" not in item or "seconds" not in item:
            raise ValueError(
                f"{where}: each item needs prompt and seconds, e.g. {{prompt: a person waves, seconds: 3}}"
            )
        unknown = sorted(set(item) - set(FIELDS))
        if unknown:
            raise ValueError(f"{where}: unknown key {unknown[0]!r}; the keys are {', '.join(FIELDS)}")
        if not isinstance(item["prompt"], str):
            raise ValueError(f"{where}: prompt must be text, got {item['prompt']!r}")
        segments.append(
            Segment(
                item["prompt"],
                _number(item, "seconds", float, where),  # type: ignore[arg-type]
                _number(item, "seed", int, where),  # type: ignore[arg-type]
                _number(item, "nfe", int, where),  # type: ignore[arg-type]
                _number(item, "omega", float, where),  # type: ignore[arg-type]
            )
        )
    return segments


def parse_timeline(text: str, source: str) -> list[Segment]:
    """The segments a timeline's text spells, checked (1 to 9.8 s each, at most 60 s in all)."""
    stripped = text.lstrip()
    if stripped.startswith("["):
        try:
            segments = parse_items(json.loads(text), source)
        except json.JSONDecodeError as e:
            raise ValueError(
                f"{source}: not valid JSON ({e.msg} at line {e.lineno}); fix it or use YAML"
            ) from None
    elif stripped.startswith("-"):
        try:
            segments = parse_items(yaml.safe_load(text), source)
        except yaml.YAMLError as e:
            raise ValueError(f"{source}: not valid YAML ({str(e).splitlines()[0]}); fix it") from None
    else:
        segments = parse_lines(text, source)
    try:
        check_segments(segments)
    except ValueError as e:
        raise ValueError(f"{source}: {e}") from None
    return segments


def read_timeline(path: Path) -> list[Segment]:
    if not path.is_file():
        raise FileNotFoundError(
            f"--timeline {path}: no such file; give a JSON, YAML or `prompt | seconds` text file"
        )
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"--timeline {path}: not UTF-8 text; save it as UTF-8") from None
    return parse_timeline(text, str(path))
