"""A caption grammar: many ways of saying what an action label's motion is, for training captions.

The Bandai clips have labels, not sentences, and people type their prompts in their own words;
the more ways the training captions say a motion, the more of those words map onto it. This
grammar is a larger, separate relative of `phrasings.json` (captions.py): it splits the "what"
into verbs, body mechanics and purposes, and the "how" into manner words, styled subjects and
"while" clauses, and joins them in several sentence shapes.

The built-in grammar is `caption_grammar.json` beside this module; a user file (JSON or YAML,
same format, every key optional) is merged on top of it: an entry replaces the built-in entry of
the same name (a label under actions or styles; the whole list for subjects and shapes), and new
labels are added that way.

    subjects: [a person, a man, my neighbour]    # plain subjects: no style words
    actions:
      forward-jumps:                  # label -> what the body does
        verbs: [jumps forward, hops ahead]          # said after a subject ("a man jumps forward")
        mechanics: [springs off both feet and lands further ahead]   # body parts; optional
        purposes: [to clear a puddle, for fun]      # frontable adverbials; optional, "" = none
      sit-down: [sits down, takes a seat]           # a bare list: verbs only
    styles:
      sleepy:                         # label -> the style's words
        how: [sleepily, drowsily]     # manner adverbials, after the action or before the subject
        who: [drowsy, a sleepy student]   # adjectives put before a subject's noun, or whole
                                          # noun phrases (starting with a, an, the, my, someone...)
        while: [yawning]              # gerund phrases, said after "while"; optional
      heavy: [heavily]                # a bare list: how only
      drowsy: sleepy                  # a string: the same words as that style
    shapes:                           # sentence templates; every caption gets a capital and a '.'
      - "{subject} {act}[ {how}][ {purpose}]"

Slots of a shape: {subject} a plain subject, {who} the subject with the style's who word, {act}
a verb or a mechanic, {how}, {purpose}, {while}. A [...] part is left out when a slot inside it
is empty; a shape with an empty bare slot (the style has no who or no while words, or drew "")
is passed over for the next one, so a styled caption always says its style. "" in
how/who/while/purposes is a choice meaning "say nothing" and may repeat, to make saying nothing
likelier (the built-in normal style does that). Half of the captions get no purpose whatever
the list holds: people seldom say why. A sentence holds one "while": a verb that has one
("turns right while walking") passes over the while shape.

Left and right: an action label with "left" or "right" in it whose twin ("walk-left" for
"walk-right") is not written in any file gets the twin's entry with left and right swapped word
for word (captions.swap_left_right), so mirrored motions get mirrored words. The built-in file
writes only the right-hand labels; their left twins are derived this way.

Phrasings never contain '#' (HumanML3D's text separator) or a line break. The order of every
list is part of the captions: they are drawn by a random generator seeded from (seed, key).
"""

from __future__ import annotations

import hashlib
import json
import random
import re
from dataclasses import dataclass, field
from pathlib import Path

from mlct.data.captions import MissingPhrasings, read_data_file, swap_left_right

BUILTIN_FILE = Path(__file__).with_name("caption_grammar.json")
TOP_KEYS = ("subjects", "actions", "styles", "shapes")
ACTION_KEYS = ("verbs", "mechanics", "purposes")
STYLE_KEYS = ("how", "who", "while")
SLOTS = ("subject", "who", "act", "how", "purpose", "while")
# a who entry starting with one of these is a whole noun phrase; anything else is an adjective
DETERMINERS = ("a", "an", "the", "my", "our", "your", "his", "her", "their", "this", "that")
NOUN_PHRASE_STARTS = (*DETERMINERS, "someone", "somebody")
# how often a caption says no purpose: people rarely give a reason, so half of the captions
# carry none whatever the purposes list holds
NO_PURPOSE_SHARE = 0.5

_SIDE = re.compile(r"(?<![A-Za-z])(left|right)(?![A-Za-z])", re.IGNORECASE)
_SLOT = re.compile(r"\{([^{}]*)\}")
_WHILE = re.compile(r"\bwhile\b", re.IGNORECASE)


@dataclass(frozen=True)
class ActionWords:
    """What the body does for one action label."""

    verbs: tuple[str, ...]
    mechanics: tuple[str, ...] = ()
    purposes: tuple[str, ...] = ("",)

    def mirrored(self) -> ActionWords:
        return ActionWords(*(tuple(swap_left_right(p) for p in ps) for ps in
                             (self.verbs, self.mechanics, self.purposes)))

    @property
    def acts(self) -> tuple[str, ...]:
        return self.verbs + self.mechanics


@dataclass(frozen=True)
class StyleWords:
    """How a style is said: manner words, styled subjects, while clauses ('' = nothing)."""

    how: tuple[str, ...] = ("",)
    who: tuple[str, ...] = ("",)
    while_: tuple[str, ...] = ("",)

    def phrases(self) -> set[str]:
        """The style's own words, for checks that a caption says only its style."""
        return {p for p in (*self.how, *self.who, *self.while_) if p}


@dataclass(frozen=True)
class Shape:
    """A parsed sentence template: a list of parts, each a literal, a slot or an optional group."""

    text: str
    parts: tuple[tuple[str, str | tuple[tuple[str, str], ...]], ...]

    def render(self, values: dict[str, str]) -> str | None:
        """The sentence body, or None when a bare slot is empty (the shape does not fit)."""
        out = []
        for kind, part in self.parts:
            if kind == "text":
                out.append(part)
            elif kind == "slot":
                if not values[part]:
                    return None
                out.append(values[part])
            elif all(values[p] for k, p in part if k == "slot"):
                out.extend(values[p] if k == "slot" else p for k, p in part)
        return " ".join("".join(out).split())


@dataclass(frozen=True)
class Layer:
    """One file's entries, before merging (None: the file leaves that list alone)."""

    subjects: tuple[str, ...] | None = None
    actions: dict[str, ActionWords] = field(default_factory=dict)
    styles: dict[str, StyleWords | str] = field(default_factory=dict)
    shapes: tuple[Shape, ...] | None = None
    source: str = "built-in"


@dataclass(frozen=True)
class Grammar:
    """The merged grammar: `actions` holds the written labels and the derived left/right twins."""

    subjects: tuple[str, ...]
    written: dict[str, ActionWords]
    styles: dict[str, StyleWords | str]
    shapes: tuple[Shape, ...]
    source: str = "built-in"
    actions: dict[str, ActionWords] = field(init=False)

    def __post_init__(self) -> None:
        actions = dict(self.written)
        for label, words in self.written.items():
            twin = swap_left_right(label)
            if twin != label and twin not in self.written:
                actions[twin] = words.mirrored()
        object.__setattr__(self, "actions", actions)

    def merged(self, layer: Layer) -> Grammar:
        g = Grammar(
            layer.subjects if layer.subjects is not None else self.subjects,
            {**self.written, **layer.actions},
            {**self.styles, **layer.styles},
            layer.shapes if layer.shapes is not None else self.shapes,
            f"{self.source} + {layer.source}",
        )
        _check_complete(g, layer.source)
        return g

    def action(self, label: str) -> ActionWords:
        if label not in self.actions:
            raise MissingPhrasings(f"no phrasings for action {label!r} ({self.source})")
        return self.actions[label]

    def style(self, label: str) -> StyleWords:
        words = self.styles.get(label)
        while isinstance(words, str):  # an alias; _check_complete rules out loops and dead ends
            words = self.styles.get(words)
        if words is None:
            raise MissingPhrasings(f"no phrasings for style {label!r} ({self.source})")
        return words


def _strings(value: object, where: str, path: str, allow_empty: bool = False) -> tuple[str, ...]:
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise ValueError(f"{path}: {where} must be a non-empty list of strings")
    for v in value:
        if "#" in v or "\n" in v or "\r" in v:
            raise ValueError(f"{path}: {where} has {v!r}: phrasings cannot contain '#' or a line break")
        if not v.strip() and not allow_empty:
            raise ValueError(f"{path}: {where} has an empty phrasing")
    return tuple(" ".join(v.split()) for v in value)


def _keys(value: dict, allowed: tuple[str, ...], where: str, path: str) -> None:
    unknown = sorted(str(k) for k in set(value) - set(allowed))
    if unknown:
        where = f"{where} has" if where else "has"
        raise ValueError(
            f"{path}: {where} unknown key(s) {', '.join(unknown)}; the keys are {', '.join(allowed)}"
        )


def _action(value: object, label: str, path: str) -> ActionWords:
    where = f"actions.{label}"
    if isinstance(value, list):
        return ActionWords(_strings(value, where, path))
    if not isinstance(value, dict):
        raise ValueError(f"{path}: {where} must be a list of verbs or {{verbs: [...], mechanics: [...], "
                         f"purposes: [...]}}")
    _keys(value, ACTION_KEYS, where, path)
    if "verbs" not in value:
        raise ValueError(f"{path}: {where} has no verbs")
    return ActionWords(
        _strings(value["verbs"], f"{where}.verbs", path),
        _strings(value["mechanics"], f"{where}.mechanics", path) if "mechanics" in value else (),
        _strings(value.get("purposes", [""]), f"{where}.purposes", path, allow_empty=True),
    )


def _style(value: object, label: str, path: str) -> StyleWords | str:
    where = f"styles.{label}"
    if isinstance(value, str):  # an alias: checked against the merged grammar
        if not value.strip() or "#" in value or "\n" in value:
            raise ValueError(f"{path}: {where} must name another style")
        return value.strip()
    if isinstance(value, list):
        return StyleWords(how=_strings(value, where, path, allow_empty=True))
    if not isinstance(value, dict):
        raise ValueError(f"{path}: {where} must be a list of manner words, {{how: [...], who: [...], "
                         f"while: [...]}} or the name of another style")
    _keys(value, STYLE_KEYS, where, path)
    return StyleWords(*(_strings(value.get(k, [""]), f"{where}.{k}", path, allow_empty=True)
                        for k in STYLE_KEYS))


def parse_shape(text: str, where: str, path: str) -> Shape:
    """'{subject} {act}[ {how}]' -> parts; raises a one-line ValueError naming `where`."""
    if not isinstance(text, str) or not text.strip() or "#" in text or "\n" in text:
        raise ValueError(f"{path}: {where} must be a one-line template without '#'")
    parts: list = []
    bare: list[str] = []
    for chunk in re.split(r"(\[[^\[\]]*\])", text.strip()):
        if not chunk:
            continue
        group = chunk.startswith("[") and chunk.endswith("]")
        body = chunk[1:-1] if group else chunk
        if "[" in body or "]" in body:
            raise ValueError(f"{path}: {where} has unbalanced or nested [...] in {text!r}")
        pieces: list[tuple[str, str]] = []
        at = 0
        for m in _SLOT.finditer(body):
            if m.group(1) not in SLOTS:
                raise ValueError(f"{path}: {where} has unknown slot {{{m.group(1)}}}; the slots are "
                                 f"{', '.join('{' + s + '}' for s in SLOTS)}")
            pieces += [("text", body[at:m.start()]), ("slot", m.group(1))]
            at = m.end()
        pieces.append(("text", body[at:]))
        if any(("{" in p or "}" in p) for k, p in pieces if k == "text"):
            raise ValueError(f"{path}: {where} has a stray brace in {text!r}")
        pieces = [(k, p) for k, p in pieces if p]
        if group:
            if not any(k == "slot" for k, _ in pieces):
                raise ValueError(f"{path}: {where} has a [...] part without a slot in {text!r}")
            parts.append(("group", tuple(pieces)))
        else:
            parts += pieces
            bare += [p for k, p in pieces if k == "slot"]
    if "act" not in bare or not ({"subject", "who"} & set(bare)):
        raise ValueError(f"{path}: {where} must have {{act}} and {{subject}} or {{who}} outside [...]")
    return Shape(text.strip(), tuple(parts))


def _parse(data: object, path: str, complete: bool) -> Layer:
    if not isinstance(data, dict):
        raise ValueError(f"{path}: expected a mapping with keys {', '.join(TOP_KEYS)}")
    _keys(data, (*TOP_KEYS, "about"), "", path)
    if complete and set(TOP_KEYS) - set(data):
        raise ValueError(f"{path}: the built-in grammar needs all of {', '.join(TOP_KEYS)}")
    actions, styles = data.get("actions") or {}, data.get("styles") or {}
    for key, value in (("actions", actions), ("styles", styles)):
        if not isinstance(value, dict):
            raise ValueError(f"{path}: {key} must map a label to its phrasings")
    for key, value in (("actions", actions), ("styles", styles)):
        for label in value:
            if not isinstance(label, str) or not label.strip() or len(label.split()) != 1 or "#" in label:
                raise ValueError(f"{path}: {key} has label {label!r}: a label is one word without '#'")
    subjects = _strings(data["subjects"], "subjects", path) if "subjects" in data else None
    shapes = None
    if "shapes" in data:
        if not isinstance(data["shapes"], list) or not data["shapes"]:
            raise ValueError(f"{path}: shapes must be a non-empty list of templates")
        shapes = tuple(parse_shape(s, f"shapes[{i}]", path) for i, s in enumerate(data["shapes"]))
        if not any(all(k != "slot" or p in ("subject", "act") for k, p in s.parts) for s in shapes):
            # a style without who or while words must still fit some shape
            raise ValueError(
                f"{path}: shapes need one template whose bare slots are only {{subject}} and {{act}}"
            )
    return Layer(
        subjects,
        {a: _action(v, a, path) for a, v in actions.items()},
        {s: _style(v, s, path) for s, v in styles.items()},
        shapes,
        path,
    )


def _check_complete(g: Grammar, path: str) -> None:
    """Aliases must end at a style with words."""
    for label, words in g.styles.items():
        seen, at = {label}, label
        while isinstance(words, str):
            if words not in g.styles:
                raise ValueError(f"{path}: styles.{at} names style {words!r}, which is not defined")
            if words in seen:
                raise ValueError(f"{path}: styles.{label} names style {g.styles[label]!r}, which loops back")
            seen.add(words)
            at, words = words, g.styles[words]


def read_grammar(path: Path | str) -> Layer:
    """A user grammar file (format in the module docstring); raises a one-line ValueError."""
    path = Path(path)
    if path.suffix.lower() not in (".json", ".yaml", ".yml"):
        raise ValueError(f"{path}: a caption grammar must be a .json, .yaml or .yml file")
    return _parse(read_data_file(path, "caption grammar"), str(path), complete=False)


def _builtin() -> Grammar:
    layer = _parse(json.loads(BUILTIN_FILE.read_text(encoding="utf-8")), str(BUILTIN_FILE), complete=True)
    assert layer.subjects is not None and layer.shapes is not None
    g = Grammar(layer.subjects, layer.actions, layer.styles, layer.shapes)
    _check_complete(g, str(BUILTIN_FILE))
    return g


BUILTIN = _builtin()


def load_grammar(path: Path | str | None = None) -> Grammar:
    """The built-in grammar, with a user file's entries on top when one is given."""
    return BUILTIN.merged(read_grammar(path)) if path else BUILTIN


def action_phrasings(action: str, grammar: Grammar | None = None) -> list[str]:
    """The distinct "what" phrasings of a label: every verb and mechanic, bare and with each purpose."""
    words = (grammar or BUILTIN).action(action)
    purposes = ("", *words.purposes)
    out = dict.fromkeys(f"{act} {p}".strip() for act in words.acts for p in purposes)
    return list(out)


def _indefinite(word: str) -> str:
    # by sound, not spelling, for the few words where they differ
    w = word.lower()
    if w.startswith(("hour", "honest", "honou", "heir")):
        return "an"
    if w.startswith(("uni", "use", "usu", "eu", "one", "once", "ewe")):
        return "a"
    return "an" if w[:1] in "aeiou" else "a"


def styled_subject(subject: str, who: str) -> str:
    """'a man' + 'tired' -> 'a tired man'; a whole noun phrase ('an old lady') stands alone."""
    if not who:
        return subject
    if who.split(" ", 1)[0].lower() in NOUN_PHRASE_STARTS:
        return who
    first, _, rest = subject.partition(" ")
    if first.lower() in DETERMINERS and rest:
        det = _indefinite(who) if first.lower() in ("a", "an") else first
        return f"{det} {who} {rest}"
    return f"{_indefinite(who)} {who} person"  # 'someone', a name: no slot for an adjective


def caption(action: str, style: str, rng: random.Random, grammar: Grammar | None = None) -> str:
    """One sentence for (action, style), e.g. 'Wearily, a nurse waves the right hand to say hello.'"""
    g = grammar or BUILTIN
    words, sw = g.action(action), g.style(style)
    # the order of the draws is part of every caption: keep it
    subject = rng.choice(g.subjects)
    act = rng.choice(words.acts)
    purpose = rng.choice(words.purposes) if rng.random() >= NO_PURPOSE_SHARE else ""
    how, who, while_ = rng.choice(sw.how), rng.choice(sw.who), rng.choice(sw.while_)
    if _WHILE.search(f"{act} {purpose}"):  # one while to a sentence: "turns while walking while yawning"
        while_ = ""
    values = {
        "subject": subject,
        "act": act,
        "purpose": purpose,
        "how": how,
        # "" leaves {who} empty, so a who shape passes and the caption keeps a style word elsewhere
        "who": styled_subject(subject, who) if who else "",
        "while": while_,
    }
    first = rng.randrange(len(g.shapes))
    for i in range(len(g.shapes)):  # a shape that needs an empty slot passes to the next one
        text = g.shapes[(first + i) % len(g.shapes)].render(values)
        if text:
            text = text.rstrip(" .")
            return text[0].upper() + text[1:] + "."
    raise AssertionError("unreachable: _parse keeps a shape that needs only a subject and an act")


def captions(
    action: str, style: str, count: int, key: str, seed: int = 0, *, grammar: Grammar | None = None
) -> list[str]:
    """`count` distinct captions for (action, style), deterministic for (key, seed).

    Fewer only when the grammar cannot say that pair `count` different ways (a tiny user entry).
    """
    g = grammar or BUILTIN
    g.action(action), g.style(style)  # a missing label is named even when count is 0
    digest = hashlib.sha256(f"{seed}:{key}".encode()).digest()
    rng = random.Random(int.from_bytes(digest[:8], "little"))
    out: dict[str, None] = {}
    for _ in range(count * 30 + 30):
        if len(out) >= count:
            break
        out.setdefault(caption(action, style, rng, g))
    return list(out)


def side_words(text: str) -> set[str]:
    """{'left', 'right'} as far as they occur as words (what swap_left_right swaps)."""
    return {m.group(0).lower() for m in _SIDE.finditer(text)}
