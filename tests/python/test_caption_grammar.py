"""The caption grammar (mlct.data.grammar): coverage, left/right, determinism, style words, user files."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from mlct.data.captions import MissingPhrasings, swap_left_right
from mlct.data.grammar import (
    BUILTIN,
    BUILTIN_FILE,
    action_phrasings,
    captions,
    load_grammar,
    read_grammar,
    side_words,
    styled_subject,
)

ACTIONS = [
    "walk", "run", "dash", "walk-back", "walk-left", "walk-right", "walk-turn-left", "walk-turn-right",
    "bow", "bye", "byebye", "guide", "respond", "call", "punch", "kick", "slash", "dance-short",
    "dance-long", "wave-both-hands", "wave-left-hand", "wave-right-hand", "raise-up-both-hands",
    "raise-up-left-hand", "raise-up-right-hand",
]
STYLES = [
    "normal", "happy", "sad", "angry", "proud", "not-confident", "masculinity", "masculine", "feminine",
    "childish", "youthful", "old", "elderly", "tired", "exhausted", "active", "musical", "giant", "chimpira",
]
PAIRS = [("walk-right", "walk-left"), ("walk-turn-right", "walk-turn-left"),
         ("wave-right-hand", "wave-left-hand"), ("raise-up-right-hand", "raise-up-left-hand")]
SIDED = {a for pair in PAIRS for a in pair}


def _has(phrase: str, text: str) -> bool:
    # whole words: 'old' is not in 'holds', 'tired' is in 'a tired man'
    return re.search(r"(?<![\w-])" + re.escape(phrase) + r"(?![\w-])", text, re.IGNORECASE) is not None


def _words(action: str) -> list[str]:
    w = BUILTIN.action(action)
    return [*w.verbs, *w.mechanics, *w.purposes]


def test_the_builtin_grammar_covers_every_bandai_label_richly():
    assert sorted(BUILTIN.actions) == sorted(ACTIONS)
    assert sorted(BUILTIN.styles) == sorted(STYLES)
    assert len(BUILTIN.subjects) >= 30 and len(set(BUILTIN.subjects)) == len(BUILTIN.subjects)
    for a in ACTIONS:
        w = BUILTIN.action(a)
        assert len(set(w.verbs)) >= 25 and len(set(w.mechanics)) >= 8, a
        assert len({p for p in w.purposes if p}) >= 6, a
        assert len(action_phrasings(a)) >= 200, a
    for s in STYLES:
        sw = BUILTIN.style(s)
        if s != "normal":
            assert len({h for h in sw.how if h}) >= 8 and len({w for w in sw.who if w}) >= 5, s
            assert "" not in sw.how and "" not in sw.who, s  # every styled caption says its style
    # a normal caption mostly says no style word at all
    assert BUILTIN.style("normal").how.count("") >= len(BUILTIN.style("normal").how) / 2


def test_action_phrasings_are_the_verbs_and_mechanics_with_and_without_each_purpose():
    w = BUILTIN.action("bow")
    ph = action_phrasings("bow")
    assert len(ph) == len(set(ph)) == len(w.acts) * (1 + len(w.purposes))
    assert "bows" in ph and "bows to apologize" in ph
    assert f"{w.mechanics[0]} {w.purposes[-1]}" in ph


def test_left_labels_are_the_right_labels_with_sides_swapped_word_for_word():
    # only the right-hand labels are written: the left ones cannot drift from them
    assert not any("left" in a for a in BUILTIN.written)
    for right, left in PAIRS:
        r, l = BUILTIN.action(right), BUILTIN.action(left)
        for field in ("verbs", "mechanics", "purposes"):
            assert getattr(l, field) == tuple(swap_left_right(p) for p in getattr(r, field)), (left, field)
        assert all(side_words(p) <= {"right"} for p in _words(right)), right
        assert all(side_words(p) <= {"left"} for p in _words(left)), left
        assert any(side_words(p) for p in _words(right))


def test_nothing_but_a_sided_label_names_a_side():
    for a in set(ACTIONS) - SIDED:
        assert [p for p in _words(a) if side_words(p)] == [], a
    style_words = [p for s in STYLES for p in BUILTIN.style(s).phrases()]
    shapes = [s.text for s in BUILTIN.shapes]
    assert [p for p in [*BUILTIN.subjects, *style_words, *shapes] if side_words(p)] == []


@pytest.mark.parametrize("right, left", PAIRS)
def test_a_left_label_never_says_right_and_a_right_label_never_says_left(right, left):
    for s in STYLES:
        for c in captions(left, s, 40, f"{left}_{s}"):
            assert "right" not in side_words(c), c
        for c in captions(right, s, 40, f"{right}_{s}"):
            assert "left" not in side_words(c), c
    assert any("left" in side_words(c) for c in captions(left, "normal", 40, "k"))


def test_captions_are_deterministic_for_key_and_seed():
    a = captions("wave-right-hand", "tired", 8, "clip_01", seed=0)
    assert a == captions("wave-right-hand", "tired", 8, "clip_01", seed=0)
    assert a != captions("wave-right-hand", "tired", 8, "clip_02", seed=0)
    assert a != captions("wave-right-hand", "tired", 8, "clip_01", seed=1)
    assert captions("walk", "normal", 3, "x") == captions("walk", "normal", 3, "x", 0)


def test_captions_are_distinct_and_as_many_as_asked():
    for a in ACTIONS:
        for s in ("normal", "old", "chimpira"):
            caps = captions(a, s, 60, f"{a}|{s}")
            assert len(caps) == len(set(caps)) == 60, (a, s)
    assert captions("bow", "sad", 0, "k") == []


# 'a one-two', 'an hour': by sound, as grammar.py's _indefinite
_BAD_ARTICLE = re.compile(r"\b(a (?!one|once|uni|use|usu|eu)[aeiou]|an (?!hour|honest|honou|heir)[^aeiou\W])",
                          re.IGNORECASE)


def _well_formed(c: str) -> bool:
    return bool(
        re.fullmatch(r"[A-Z][^#\n\r]*[a-z0-9)'\"]\.", c)
        and "  " not in c and " ," not in c and ",," not in c and ", ." not in c
        and not re.search(r"[{}\[\]]", c)
        and not _BAD_ARTICLE.search(c)
        and not re.search(r"\bwhile\b.*\bwhile\b", c)
        and not re.search(r"\b(\w+) \1\b", c)  # no 'the the'
    )


def test_every_caption_of_every_action_and_style_is_a_well_formed_sentence():
    # every pair, not only the ones the Bandai clips have: mirrors and new combinations ask for them
    for a in ACTIONS:
        for s in STYLES:
            for c in captions(a, s, 20, f"{a}/{s}", seed=3):
                assert _well_formed(c), c


def test_a_caption_says_only_its_own_style():
    own = {s: BUILTIN.style(s).phrases() for s in STYLES}
    for a in ("walk", "run", "bye", "guide", "wave-left-hand", "raise-up-both-hands", "dance-short"):
        for s in STYLES:
            foreign = set().union(*(own[o] for o in STYLES if o != s)) - own[s]
            for c in captions(a, s, 25, f"{a}.{s}"):
                leaked = [p for p in foreign if _has(p, c)]
                assert leaked == [], (s, c, leaked)
                if s != "normal":  # and always says it
                    assert any(_has(p, c) for p in own[s]), (s, c)


def test_the_plain_words_carry_no_style():
    plain = [*BUILTIN.subjects, *(p for a in ACTIONS for p in _words(a))]
    for s in STYLES:
        for phrase in BUILTIN.style(s).phrases():
            assert [t for t in plain if _has(phrase, t)] == [], (s, phrase)


def test_styled_subjects_take_the_right_article():
    assert styled_subject("a man", "tired") == "a tired man"
    assert styled_subject("a nurse", "elderly") == "an elderly nurse"
    assert styled_subject("an office worker", "sad") == "a sad office worker"
    assert styled_subject("my neighbour", "proud") == "my proud neighbour"
    assert styled_subject("someone", "angry") == "an angry person"
    assert styled_subject("a man", "an old lady") == "an old lady"
    assert styled_subject("a man", "") == "a man"


def test_unknown_labels_are_named():
    with pytest.raises(MissingPhrasings, match=r"^no phrasings for action 'jump' \(built-in\)$"):
        captions("jump", "normal", 3, "k")
    with pytest.raises(MissingPhrasings, match=r"^no phrasings for style 'sleepy' \(built-in\)$"):
        captions("walk", "sleepy", 3, "k")
    with pytest.raises(MissingPhrasings):
        action_phrasings("jump")


def test_the_data_file_is_readable_json():
    text = BUILTIN_FILE.read_text(encoding="utf-8")
    assert text == json.dumps(json.loads(text), indent=2, ensure_ascii=False) + "\n"


def _write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def test_a_user_file_adds_labels_and_replaces_builtin_entries(tmp_path):
    p = _write(tmp_path, "g.yaml", """
actions:
  forward-jumps:
    verbs: [jumps forward, hops ahead]
    mechanics: [springs off both feet and lands further ahead]
    purposes: [to clear a puddle]
  bow: [bows very deeply]
  wave-right-hand: [flaps the right hand]
styles:
  sleepy: {how: [sleepily], who: [drowsy, a sleepy student], while: [yawning]}
  heavy: [heavily]
  drowsy: sleepy
""")
    g = load_grammar(p)
    assert g.source == f"built-in + {p}"
    assert action_phrasings("forward-jumps", g) == [
        "jumps forward", "jumps forward to clear a puddle", "hops ahead", "hops ahead to clear a puddle",
        "springs off both feet and lands further ahead",
        "springs off both feet and lands further ahead to clear a puddle",
    ]
    assert g.action("bow").verbs == ("bows very deeply",) and g.action("bow").purposes == ("",)
    assert g.action("walk") == BUILTIN.action("walk")  # the others stay
    # the derived left twin follows the user's right entry
    assert g.action("wave-left-hand").verbs == ("flaps the left hand",)
    caps = captions("forward-jumps", "sleepy", 6, "clip", grammar=g)
    assert len(caps) == 6 and all(_well_formed(c) for c in caps)
    assert all(any(w in c.lower() for w in ("sleepily", "drowsy", "sleepy student", "yawning")) for c in caps)
    assert captions("bow", "drowsy", 4, "k", grammar=g) == captions("bow", "sleepy", 4, "k", grammar=g)
    # a style with manner words only still says them in every caption
    assert all("heavily" in c.lower() for c in captions("bow", "heavy", 20, "k", grammar=g))
    assert "forward-jumps" not in BUILTIN.actions  # the built-in grammar is not touched
    with pytest.raises(MissingPhrasings):
        captions("forward-jumps", "normal", 1, "k")


def test_a_user_file_may_write_a_left_label_and_replace_subjects_and_shapes(tmp_path):
    p = _write(tmp_path, "g.json", json.dumps({
        "subjects": ["a robot"],
        "actions": {"wave-left-hand": ["salutes with the left hand"]},
        "shapes": ["{subject} {act}[ {how}]", "{who} {act}"],
    }))
    g = load_grammar(p)
    assert g.action("wave-left-hand").verbs == ("salutes with the left hand",)
    assert g.action("wave-right-hand") == BUILTIN.action("wave-right-hand")
    caps = captions("wave-left-hand", "giant", 5, "k", grammar=g)
    giants = ("A robot salutes", "A giant", "A huge", "An ", "A towering", "A hulking", "A troll")
    assert caps and all(c.startswith(giants) for c in caps)
    assert load_grammar(None) is BUILTIN


@pytest.mark.parametrize("name, text, message", [
    ("g.yaml", "- walk\n- run\n", "{p}: expected a mapping with keys subjects, actions, styles, shapes"),
    ("g.yaml", "verbs:\n  jump: [jumps]\n",
     "{p}: has unknown key(s) verbs; the keys are subjects, actions, styles, shapes, about"),
    ("g.yaml", "actions: [a, b]\n", "{p}: actions must map a label to its phrasings"),
    ("g.yaml", "actions:\n  jump: jumps\n",
     "{p}: actions.jump must be a list of verbs or {verbs: [...], mechanics: [...], purposes: [...]}"),
    ("g.yaml", "actions:\n  jump: {verbs: jumps}\n",
     "{p}: actions.jump.verbs must be a non-empty list of strings"),
    ("g.yaml", "actions:\n  jump: {verbs: []}\n",
     "{p}: actions.jump.verbs must be a non-empty list of strings"),
    ("g.yaml", "actions:\n  jump: {verbs: [jumps], purposes: [3]}\n",
     "{p}: actions.jump.purposes must be a non-empty list of strings"),
    ("g.yaml", "actions:\n  jump: {mechanics: [bends the knees]}\n", "{p}: actions.jump has no verbs"),
    ("g.yaml", "actions:\n  jump: {verbs: [jumps], how: [high]}\n",
     "{p}: actions.jump has unknown key(s) how; the keys are verbs, mechanics, purposes"),
    ("g.yaml", "actions:\n  jump: ['jumps #1']\n",
     "{p}: actions.jump has 'jumps #1': phrasings cannot contain '#' or a line break"),
    ("g.yaml", "actions:\n  jump: {verbs: [jumps], purposes: ['']}\n  hop: {verbs: ['']}\n",
     "{p}: actions.hop.verbs has an empty phrasing"),
    ("g.yaml", "actions:\n  big jump: [jumps]\n",
     "{p}: actions has label 'big jump': a label is one word without '#'"),
    ("g.yaml", "styles:\n  heavy: {how: [heavily], whom: [x]}\n",
     "{p}: styles.heavy has unknown key(s) whom; the keys are how, who, while"),
    ("g.yaml", "styles:\n  heavy: 3\n", "{p}: styles.heavy must be a list of manner words, {how: [...], "
     "who: [...], while: [...]} or the name of another style"),
    ("g.yaml", "styles:\n  heavy: {who: ['a #1 fan']}\n",
     "{p}: styles.heavy.who has 'a #1 fan': phrasings cannot contain '#' or a line break"),
    ("g.yaml", "styles:\n  heavy: sleepy\n", "{p}: styles.heavy names style 'sleepy', which is not defined"),
    ("g.yaml", "styles:\n  a: b\n  b: a\n", "{p}: styles.a names style 'b', which loops back"),
    ("g.yaml", "subjects: a robot\n", "{p}: subjects must be a non-empty list of strings"),
    ("g.yaml", "shapes: ['{subject} {act} {mood}']\n",
     "{p}: shapes[0] has unknown slot {mood}; the slots are {subject}, {who}, {act}, {how}, {purpose}, "
     "{while}"),
    ("g.yaml", "shapes: ['{subject} [{how}]']\n", "{p}: shapes[0] must have {act} and {subject} or {who} "
     "outside [...]"),
    ("g.yaml", "shapes: ['{subject} {act} [{how}']\n",
     "{p}: shapes[0] has unbalanced or nested [...] in '{subject} {act} [{how}'"),
    ("g.yaml", "shapes: ['{subject} {act}[ {how}[ {purpose}]]']\n",
     "{p}: shapes[0] has unbalanced or nested [...] in '{subject} {act}[ {how}[ {purpose}]]'"),
    ("g.yaml", "shapes: ['{who} {act}', '{subject} {act} while {while}']\n",
     "{p}: shapes need one template whose bare slots are only {subject} and {act}"),
    ("g.yaml", "actions:\n  jump: [jumps\n",
     "{p}: not valid YAML (line 3: expected ',' or ']', but got '<stream end>')"),
    ("g.json", '{"actions": {"jump": ["jumps"],}}',
     "{p}: not valid JSON (line 1: Expecting property name enclosed in double quotes)"),
    ("g.txt", "", "{p}: a caption grammar must be a .json, .yaml or .yml file"),
])
def test_malformed_user_files_give_one_line(tmp_path, name, text, message):
    p = _write(tmp_path, name, text)
    with pytest.raises(ValueError) as e:
        load_grammar(p)
    assert str(e.value) == message.replace("{p}", str(p))
    assert "\n" not in str(e.value)


def test_a_missing_user_file_is_named(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"nope.yaml: no such caption grammar file$"):
        read_grammar(tmp_path / "nope.yaml")
