"""A prompt as a plan: ordered segments, each with its text, action, style, seconds, whether the model
can perform it, and the body part it drives ("whole", or the arms / one arm of a gesture that rides on
a locomotion). Pure and deterministic: plan(prompt, lexicon) reads nothing; the lexicon is
plan_lexicon.json (mlct.inference.plan_lexicon). web/src/text/plan.ts is its twin, step for step, and
replays tests/vectors/plan.json.

The steps: words and punctuation; parts at sequence words ("then", "after that", "finally", commas,
"and" before a verb, "before"/"after" reordering) and at simultaneity words ("while", "as", "at the
same time"); each part read on its own (its action from the vocabulary, its unknown verbs, its style,
its asked seconds and repeats); parts without an action joined to their neighbours; simultaneous
parts as a locomotion with gesture layers; seconds from the asked ones or each action's typical
length, the total kept within the timeline's 60 s.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

MAX_TOTAL_S = 60.0  # the timeline's (mlct.inference.timeline)
SEGMENT_SECONDS = (1.0, 9.8)
PRONOUNS = ("he", "she", "they", "it", "we", "i", "you")
BASE_AFTER = ("to", "can", "will", "must", "should", "please", "lets", "let's", "and", "then", "n't",
              "dont", "don't", "would", "could", "shall", "may", "might") + PRONOUNS  # fmt: skip
AS_NOT = ("if", "though", "well", "much", "many", "soon", "long", "far", "fast", "high", "a", "an", "the")
SIDE_WORDS = ("left", "right", "both", "hand", "hands", "arm", "arms", "leg", "legs", "foot", "fist")
SECONDS_WORDS = ("second", "seconds", "sec", "secs", "s")
_TOKEN = re.compile(r"\d+(?:\.\d+)?|[a-z]+(?:[-'][a-z]+)*|[,;.!?:]")


@dataclass(frozen=True)
class Lexicon:
    """plan_lexicon.json decoded once: verb forms -> (lemma, kind, also a noun)."""

    raw: dict
    forms: dict[str, tuple[str, str, bool]]
    order: tuple[str, ...]


def lexicon_of(raw: dict) -> Lexicon:
    forms: dict[str, tuple[str, str, bool]] = {}
    for line in raw["verbs"]:
        parts = line.split(" ")
        lemma, noun = parts[0], len(parts) > 3
        for form, kind in ((parts[0], "base"), (parts[2], "s"), (parts[1], "ing")):
            if form not in forms:
                forms[form] = (lemma, kind, noun)
    return Lexicon(raw, forms, tuple(raw["actions"]))


def tokens(prompt: str) -> list[str]:
    """Lowercase words, numbers and punctuation; "person's" -> "person"; "3s" -> "3", "s"."""
    text = prompt.lower().replace("\u2019", "'").replace("'s ", " ").replace("'s", " ")
    text = re.sub(r"(\d)([a-z])", r"\1 \2", text)
    return _TOKEN.findall(text)


@dataclass(eq=False)  # parts are compared by identity
class Part:
    words: list[str]
    sim: bool = False  # at the same time as the part before it
    repeat: int = 1
    seconds: float | None = None
    action: str | None = None
    unknown: list[str] = field(default_factory=list)
    style: str | None = None
    verb: str | None = None  # the word naming its action, lent to a next part that omits its verb


def _number(word: str, lex: Lexicon) -> float | None:
    if re.fullmatch(r"\d+(?:\.\d+)?", word):
        return float(word)
    value = lex.raw["numbers"].get(word)
    return None if value is None else float(value)


def _verb_start(words: list[str], i: int, lex: Lexicon) -> bool:
    """Whether words[i] begins a new clause: a verb's -s or -ing form (or base, imperative), not a
    body part ("hands and knees")."""
    if i >= len(words):
        return False
    w = words[i]
    if w in ("then", "slowly", "quickly", "also", "finally", "immediately", "suddenly"):
        return _verb_start(words, i + 1, lex)
    if w in lex.raw["plural_nouns"] or w in lex.raw["determiners"] or w in PRONOUNS:
        return w in PRONOUNS
    return w in lex.forms


def split_parts(words: list[str], lex: Lexicon) -> list[Part]:
    """Parts at the sequence and simultaneity words, in time order."""
    parts: list[Part] = []
    current: list[str] = []
    sim_next = False
    swap: list[tuple[int, str]] = []  # (part index, "before"|"after"): reorderings

    lead = False  # "while walking, waves": the part after the comma rides with the first

    def close(next_sim: bool) -> None:
        nonlocal current, sim_next, lead
        if current:
            parts.append(Part(current, sim=sim_next and bool(parts)))
            current, sim_next = [], next_sim or (lead and len(parts) == 1)
            lead = False
        else:
            lead = lead or (next_sim and not parts)
            sim_next = sim_next or next_sim

    acts = lex.raw["actions"]
    gesture_verbs = {v for a in lex.raw["gestures"] if a in acts for v in acts[a]["verbs"]}
    loco_verbs = {v for a in lex.raw["locomotion"] if a in acts for v in acts[a]["verbs"]}
    i = 0
    while i < len(words):
        w = words[i]
        nxt = words[i + 1] if i + 1 < len(words) else ""
        form = lex.forms.get(w)
        if (
            form is not None
            and form[1] == "ing"
            and form[0] in gesture_verbs
            and current
            and current[-1] not in lex.raw["determiners"]
            and any(x in lex.forms and lex.forms[x][0] in loco_verbs for x in current)
        ):
            # "walks forward waving": the participle rides on the locomotion
            close(True)
            current.append(w)
        elif w in ",;.!?:":
            close(False)
        elif w in ("then", "finally", "afterwards", "afterward", "later", "next") and not (
            w == "next" and current and current[-1] in lex.raw["prepositions"]
        ):
            close(False)
        elif w == "after" and nxt == "that":
            close(False)
            i += 1
        elif w == "followed" and nxt == "by":
            close(False)
            i += 1
        elif w == "and" and words[i + 1 : i + 5] == ["at", "the", "same", "time"]:
            close(True)
            i += 4
        elif w == "at" and words[i + 1 : i + 4] == ["the", "same", "time"]:
            if current:  # "... waves at the same time": this part rides on the one before
                parts.append(Part(current, sim=True))
                current, sim_next = [], False
            else:
                sim_next = True
            i += 3
        elif w == "simultaneously":
            if current:
                parts.append(Part(current, sim=True))
                current, sim_next = [], False
            else:
                sim_next = True
        elif w == "and" and (nxt == "then" or _verb_start(words, i + 1, lex)):
            close(False)
        elif w in ("while", "whilst", "meanwhile"):
            close(True)
        elif (
            w == "as"
            and nxt not in AS_NOT
            and (current[-1:] != ["as"])
            and (nxt in PRONOUNS or (nxt in lex.forms and lex.forms[nxt][1] in ("s", "ing")))
            and not (current and current[-1] in ("such", "same"))
        ):
            close(True)
        elif w in ("before", "after"):
            close(False)
            swap.append((len(parts), w))
        else:
            current.append(w)
        i += 1
    close(False)
    for index, word in swap:
        if word == "before" and index == 0 and len(parts) > 1:
            parts[0], parts[1] = parts[1], parts[0]  # "before B, A": A first
        elif word == "after" and 0 < index < len(parts):
            parts[index - 1], parts[index] = parts[index], parts[index - 1]  # "A after B": B first
    return parts


def _family_tokens(words: list[str], action: str, lex: Lexicon) -> list[int]:
    entry = lex.raw["actions"][action]
    governed = lex.raw["governed"]
    out = []
    for i, w in enumerate(words):
        if w in entry["nouns"]:
            out.append(i)
            continue
        form = lex.forms.get(w)
        lemma = form[0] if form else w
        if lemma in entry["verbs"] and (
            lemma not in governed or any(x in governed[lemma] for x in words[i + 1 :])
        ):
            out.append(i)
    return out


def choose_action(words: list[str], lex: Lexicon) -> tuple[str | None, int | None]:
    """The action a part names and the index of the word that names it: among the actions whose words
    appear and whose needed context is all there, the one that needs the most; ties in table order."""
    best: tuple[int, str, int] | None = None
    for action in lex.order:
        found = _family_tokens(words, action, lex)
        if not found:
            continue
        needs = lex.raw["actions"][action].get("needs", [])
        if all(any(w in group for w in words) for group in needs):
            if best is None or len(needs) > best[0]:
                best = (len(needs), action, found[0])
    return (best[1], best[2]) if best else (None, None)


def _is_candidate(words: list[str], i: int, first: int, lex: Lexicon) -> bool:
    """Whether words[i] stands where a verb stands (not a noun after 'the', 'on', 'two', ...)."""
    form = lex.forms.get(words[i])
    if (
        form is None
        or words[i] in lex.raw["ignore"]
        or any(words[i] in v for v in lex.raw["styles"].values())
    ):
        return False
    prev = words[i - 1] if i > 0 else ""
    closed = set(lex.raw["determiners"]) | set(lex.raw["prepositions"])
    kind = form[1]
    if kind == "s":
        if words[i] in lex.raw["plural_nouns"] or prev in closed or _number(prev, lex) is not None:
            return False
        return not (i > first and _is_candidate(words, i - 1, first, lex) and lex.forms[prev][1] != "base")
    if kind == "ing":
        return prev not in lex.raw["determiners"]
    if i == first:
        # "kid waving left hand": a noun before the part's verb is its subject, not an imperative
        return not (form[2] and any(lex.forms.get(w, ("", "base"))[1] != "base" for w in words[i + 1 :]))
    if prev == "to":
        # "to jump over", "to pick up": a verb; "to school": a destination
        after = words[i + 1] if i + 1 < len(words) else ""
        return not form[2] or after in lex.raw["determiners"] or after in lex.raw["prepositions"]
    return prev in BASE_AFTER


def unknown_words(words: list[str], lex: Lexicon) -> list[str]:
    """The words of a part that name an action outside the vocabulary."""
    raw = lex.raw
    family_verbs = {v for a in lex.order for v in raw["actions"][a]["verbs"]}
    family_nouns = {n for a in lex.order for n in raw["actions"][a]["nouns"]}
    first = next((i for i, w in enumerate(words) if w not in raw["ignore"]), 0)
    out: list[str] = []
    for i, w in enumerate(words):
        nxt = words[i + 1] if i + 1 < len(words) else ""
        if w in raw["unknown_nouns"] and not (
            i > 0
            and (
                words[i - 1] in raw["unknown_noun_exempt_after"]
                or (
                    i > 1
                    and words[i - 2] in raw["unknown_noun_exempt_after"]
                    and words[i - 1] in raw["determiners"]
                )
            )
        ):
            out.append(w)
            continue
        if not _is_candidate(words, i, first, lex):
            continue
        lemma = lex.forms[w][0]
        if nxt in raw["phrasal_unknown"].get(lemma, []):
            out.append(f"{lemma} {nxt}")
        elif lemma in raw["light"] or lemma in family_verbs:
            if lemma in raw["light_objects"]:
                obj = _object(words, i + 1, lex)
                if obj and not any(
                    o in family_nouns or lex.forms.get(o, ("",))[0] in family_verbs for o in obj
                ):
                    out.append(obj[-1])
            elif (
                lemma in raw["governed"]
                and lemma not in raw["light"]
                and not any(x in raw["governed"][lemma] for x in words[i + 1 :])
                and choose_action(words, lex)[0] is None
            ):
                out.append(lemma)
        else:
            out.append(lemma)
    return list(dict.fromkeys(out))


def _object(words: list[str], start: int, lex: Lexicon) -> list[str]:
    """The noun phrase after a light verb ("does [a] cartwheel"), up to a preposition or the end."""
    out = []
    for w in words[start:]:
        if w in lex.raw["prepositions"] or w in ",;.!?:" or w in ("and", "then"):
            break
        if w in lex.raw["determiners"] or w in lex.raw["ignore"] or _number(w, lex) is not None:
            continue
        out.append(w)
    return out


def style_of(words: list[str], lex: Lexicon) -> str | None:
    """The style concept the words ask for (most style words; ties in the vocabulary's order)."""
    best, count = None, 0
    for style, vocab in lex.raw["styles"].items():
        n = sum(1 for w in words if w in vocab)
        if n > count:
            best, count = style, n
    return best


def label_style(action: str, concept: str | None, lex: Lexicon) -> str:
    """The style concept spelled as the action's dataset spells it; "normal" when it has none such."""
    styles = lex.raw["styles_of"].get(action, ["normal"])
    if concept is None:
        return "normal"
    names = lex.raw["style_names"]
    if concept in names["both"]:
        has1, has2 = "old" in styles, "elderly" in styles
        table = names["both"] if has1 and has2 else names["dataset-1"] if has1 else names["dataset-2"]
        concept = table[concept]
    return concept if concept in styles else "normal"


def _read_amounts(part: Part, lex: Lexicon) -> None:
    """Takes "for 3 seconds", "twice", "three times" out of the part's words."""
    words, kept, i = part.words, [], 0
    while i < len(words):
        w = words[i]
        n = _number(w, lex)
        nxt = words[i + 1] if i + 1 < len(words) else ""
        if n is not None and nxt in SECONDS_WORDS and (w not in ("a", "an") or nxt == "second"):
            part.seconds = n
            if kept and kept[-1] == "for":
                kept.pop()
            i += 2
            continue
        if n is not None and nxt == "few" and i + 2 < len(words) and words[i + 2] in SECONDS_WORDS:
            part.seconds = 3.0
            i += 3
            continue
        if n is not None and nxt == "times" and w not in ("a", "an"):
            part.repeat = max(1, min(int(n), 10))
            i += 2
            continue
        if w in lex.raw["repeats"]:
            part.repeat = int(lex.raw["repeats"][w])
            i += 1
            continue
        kept.append(w)
        i += 1
    part.words = kept


def _read(part: Part, lex: Lexicon) -> None:
    part.unknown = unknown_words(part.words, lex)
    part.action, index = choose_action(part.words, lex)
    part.verb = part.words[index] if index is not None else None
    part.style = style_of(part.words, lex)


def _nearest(part: Part, lex: Lexicon) -> str:
    for word in part.unknown:
        lemma = word.split(" ")[0]
        for action, words in lex.raw["nearest"].items():
            if (lemma in words or word in words) and action in lex.raw["actions"]:
                return action
    return lex.order[0]


def read_parts(parts: list[Part], lex: Lexicon) -> list[Part]:
    """Each part read; a part without an action takes the verb before it when it names a side or
    that verb's noun ("then his right hand", "then a kick") and is otherwise joined to the part after
    it (its style and seconds kept: "slowly, a person walks"), or dropped ("stops")."""
    for part in parts:
        _read_amounts(part, lex)
        _read(part, lex)
    out: list[Part] = []
    carried: Part | None = None
    for part in parts:
        if part.action is None and not part.unknown and out and out[-1].verb and out[-1].action:
            nouns = lex.raw["actions"][out[-1].action]["nouns"]
            if any(w in SIDE_WORDS or w in nouns for w in part.words):
                part.words = [out[-1].verb, *part.words]
                _read(part, lex)
        if part.action is None and not part.unknown:
            if carried is None:
                carried = Part([], style=part.style, seconds=part.seconds)
            else:
                carried.style = carried.style or part.style
                carried.seconds = carried.seconds or part.seconds
            continue
        if carried is not None:
            part.style = part.style or carried.style
            part.seconds = part.seconds or carried.seconds
            carried = None
        out.append(part)
    return out


def _round(x: float) -> float:
    """To 0.1 s, halves up (the same in TypeScript: no banker's rounding)."""
    return math.floor(x * 10 + 0.5) / 10


def plan(prompt: str, lexicon: Lexicon) -> dict:
    """The plan of a prompt: {"prompt", "segments": [{text, action, style, seconds, start, known,
    layer, unknown}], "unknown": [words], "seconds"}. A segment the model cannot perform has
    known false, the words that made it so, and as its action the nearest known one."""
    lex = lexicon
    words = tokens(prompt)
    parts = read_parts(split_parts(words, lex), lex)
    if not parts:
        # no word the vocabulary knows and no verb it does not: say so rather than guess
        parts = [Part(words)]
    style = None  # the subject's style ("an old man ... then ...") holds until another is asked
    for part in parts:
        style = part.style = part.style or style
    groups: list[list[Part]] = []
    for part in parts:
        if part.sim and groups:
            groups[-1].append(part)
        else:
            groups.append([part])
    timed: list[tuple[list[dict], float]] = []
    for group in groups:
        for segs, owners in _group_segments(group, lex):
            seconds = _seconds(segs, owners, lex)
            for _ in range(owners[0].repeat):
                timed.append(([dict(s) for s in segs], seconds))
    total = sum(seconds for _, seconds in timed)
    scale = MAX_TOTAL_S / total if total > MAX_TOTAL_S else 1.0
    segments: list[dict] = []
    start = 0.0
    for segs, seconds in timed:
        if scale < 1.0:
            seconds = max(SEGMENT_SECONDS[0], math.floor(seconds * scale * 10) / 10)
        for s in segs:
            s["seconds"], s["start"] = seconds, _round(start)
            segments.append(s)
        start += seconds
    unknown = list(dict.fromkeys(w for s in segments for w in s["unknown"]))
    return {"prompt": prompt, "segments": segments, "unknown": unknown, "seconds": _round(start)}


def _segment(part: Part, layer: str, lex: Lexicon) -> dict:
    action = part.action if part.action is not None else _nearest(part, lex)
    return {
        "text": " ".join(part.words),
        "action": action,
        "style": label_style(action, part.style, lex),
        "seconds": 0.0,
        "start": 0.0,
        "known": part.action is not None and not part.unknown,
        "layer": layer,
        "unknown": list(part.unknown),
    }


def _seconds(segs: list[dict], group: list[Part], lex: Lexicon) -> float:
    """Asked (the first part of the group that asks), else the typical length of the group's first
    segment; within the timeline's segment range."""
    asked = next((p.seconds for p in group if p.seconds), None)
    seconds = asked if asked else float(lex.raw["typical_seconds"].get(segs[0]["action"], 4.0))
    return min(max(_round(seconds), SEGMENT_SECONDS[0]), SEGMENT_SECONDS[1])


def _group_segments(group: list[Part], lex: Lexicon) -> list[tuple[list[dict], list[Part]]]:
    """Simultaneous parts as spans of time, each (its segments, the parts they come from): the
    locomotion whole with each gesture a layer on it (its arm, or both arms); two locomotions are one,
    the more particular ("walks while turning left"); a part that cannot ride on a locomotion, or a
    group without one, gets a span of its own after it."""
    if len(group) == 1:
        return [([_segment(group[0], "whole", lex)], group)]
    loco = lex.raw["locomotion"]
    gestures = lex.raw["gestures"]
    walks = [p for p in group if p.action in loco and not p.unknown]
    if not walks:
        return [([_segment(p, "whole", lex)], [p]) for p in group]
    base = next((p for p in walks if p.action != loco[0]), walks[0])
    span, owners = [_segment(base, "whole", lex)], [base]
    after: list[tuple[list[dict], list[Part]]] = []
    for p in group:
        if p in walks:
            if p is not base:
                owners.append(p)
        elif p.unknown or p.action in gestures:
            span.append(_segment(p, "arms" if p.unknown else gestures[p.action], lex))
            owners.append(p)
        else:
            after.append(([_segment(p, "whole", lex)], [p]))
    return [(span, owners), *after]
