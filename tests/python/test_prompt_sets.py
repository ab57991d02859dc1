"""The frozen prompt sets (tests/prompts) and their loader: coverage, uniqueness, labels that exist in
the data, no overlap with the training captions, and the held-out file's checksum."""

from __future__ import annotations

import gzip
import json
import re
from collections import Counter
from pathlib import Path

import pytest

from mlct.eval.prompt_sets import (
    ACTIONS,
    STYLES_OF,
    PromptCase,
    load_prompt_set,
    prompt_key,
    prompt_set_path,
    prompt_set_sha256,
)

ROOT = Path(__file__).resolve().parents[2]
REFERENCE_CAPTIONS = ROOT / "tests" / "fixtures" / "captions" / "bandai_reference.json.gz"
HELDOUT_SHA256 = "8fbd98459b18c7f975f884b3c4d8bb72cf4eedafc5aef7ea7f03d2b46577df06"
MINIMUM_PER_ACTION = {"heldout": 10, "selection": 4}
ID_PATTERN = {"heldout": r"heldout-\d{4}", "selection": r"select-\d{4}"}


@pytest.fixture(scope="module")
def sets() -> dict[str, list[PromptCase]]:
    return {name: load_prompt_set(name) for name in MINIMUM_PER_ACTION}


def _words(prompt: str) -> set[str]:
    return set(re.findall(r"[a-z]+", prompt.lower()))


def test_held_out_set_is_frozen():
    actual = prompt_set_sha256("heldout")
    assert actual == HELDOUT_SHA256, (
        f"tests/prompts/heldout.jsonl changed (sha256 {actual}): the held-out set is frozen; "
        "restore it and put any new prompts in a new version file (e.g. tests/prompts/heldout-v2.jsonl)"
    )


def test_sizes(sets):
    assert len(sets["heldout"]) >= 260
    assert len(sets["selection"]) >= 96


@pytest.mark.parametrize("name", list(MINIMUM_PER_ACTION))
def test_every_action_is_covered(sets, name):
    counts = Counter(c.action for c in sets[name])
    assert set(counts) == set(ACTIONS)
    thin = {a: n for a, n in counts.items() if n < MINIMUM_PER_ACTION[name]}
    assert not thin, f"{name}: too few prompts for {thin}"


def test_styled_actions_spread_over_their_styles(sets):
    for action, styles in STYLES_OF.items():
        if len(styles) == 1:
            continue
        used = Counter(c.style for c in sets["heldout"] if c.action == action)
        # about a third ask for the normal style (no style word), the rest for several others
        assert 0.25 <= used["normal"] / sum(used.values()) <= 0.45, (action, used)
        assert len(used) >= min(len(styles), 7), (action, used)


@pytest.mark.parametrize("name", list(MINIMUM_PER_ACTION))
def test_ids_are_unique_and_numbered(sets, name):
    ids = [c.id for c in sets[name]]
    assert len(set(ids)) == len(ids)
    assert all(re.fullmatch(ID_PATTERN[name], i) for i in ids)


def test_prompts_are_unique_within_and_across_sets(sets):
    keys = Counter(prompt_key(c.prompt) for cases in sets.values() for c in cases)
    assert [k for k, n in keys.items() if n > 1] == []


@pytest.mark.parametrize("name", list(MINIMUM_PER_ACTION))
def test_styles_exist_for_their_action(sets, name):
    bad = [c.id for c in sets[name] if c.style not in STYLES_OF[c.action]]
    assert bad == []


@pytest.mark.parametrize("name", list(MINIMUM_PER_ACTION))
def test_sides_are_exact(sets, name):
    """A left-hand or leftward label says left and never right (and the reverse); no other label
    names a side, so a model cannot be scored on a side the prompt did not ask for."""
    for c in sets[name]:
        words = _words(c.prompt)
        side = next((s for s in ("left", "right") if s in c.action.split("-")), None)
        if side:
            other = "right" if side == "left" else "left"
            assert words & {side, f"{side}ward"} and not words & {other, f"{other}ward"}, c
        else:
            assert not words & {"left", "right", "leftward", "rightward"}, c


@pytest.mark.parametrize("name", list(MINIMUM_PER_ACTION))
def test_two_hand_labels_say_two_hands(sets, name):
    for c in sets[name]:
        words = _words(c.prompt)
        if c.action.endswith("both-hands"):
            assert words & {"both", "two", "hands", "arms"}, c
        elif c.action.endswith(("left-hand", "right-hand")):
            assert not words & {"both", "two", "hands", "arms"}, c


def test_no_prompt_is_a_training_caption(sets):
    # the reference maps a clip key to its captions; only the comparison is made, nothing is shown
    reference = json.loads(gzip.decompress(REFERENCE_CAPTIONS.read_bytes()))
    captions = {prompt_key(text) for texts in reference.values() for text in texts}
    assert len(captions) > 1000
    clashes = [c.id for cases in sets.values() for c in cases if prompt_key(c.prompt) in captions]
    assert clashes == [], f"these prompts equal a training caption; rewrite them: {clashes}"


def test_prompt_key_ignores_case_space_and_punctuation():
    assert prompt_key("  Bye-bye!  ") == prompt_key("bye bye") == "bye bye"
    assert prompt_key("Walk  Forward.") == "walk forward"
    assert prompt_key("walk left") != prompt_key("walk right")


def test_names_and_paths_resolve_to_the_same_set(tmp_path):
    assert prompt_set_path("heldout") == ROOT / "tests" / "prompts" / "heldout.jsonl"
    path = tmp_path / "mine.jsonl"
    path.write_bytes((ROOT / "tests" / "prompts" / "selection.jsonl").read_bytes())
    assert load_prompt_set(path) == load_prompt_set("selection")
    assert load_prompt_set(str(path)) == load_prompt_set("selection")
    assert prompt_set_sha256(path) == prompt_set_sha256("selection")


def test_a_case_round_trips(tmp_path):
    row = {
        "id": "x-1",
        "prompt": "a kid waves the left hand",
        "action": "wave-left-hand",
        "style": "youthful",
    }
    path = tmp_path / "one.jsonl"
    path.write_text(json.dumps(row) + "\n\n")
    assert load_prompt_set(path) == [PromptCase(**row)]


GOOD = {"id": "t-1", "prompt": "a person bows", "action": "bow", "style": "normal"}


def _write(tmp_path: Path, *lines: str) -> Path:
    path = tmp_path / "set.jsonl"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_missing_set_is_a_one_line_error(tmp_path):
    with pytest.raises(FileNotFoundError) as e:
        load_prompt_set("heldout-v9")
    expected = (
        f"prompt set {ROOT / 'tests' / 'prompts' / 'heldout-v9.jsonl'} does not exist; "
        "name one of heldout, selection or give the path of a .jsonl file"
    )
    assert str(e.value) == expected
    with pytest.raises(FileNotFoundError, match="does not exist"):
        prompt_set_sha256(tmp_path / "none.jsonl")


@pytest.mark.parametrize(
    ("second_line", "message"),
    [
        ('{"id": "t-2", "prompt": "bows"', ":2: not valid JSON (Expecting ',' delimiter); "
         "write one JSON object per line"),
        ('["t-2", "bows"]', ":2: expected a JSON object with keys id, prompt, action, style"),
        (json.dumps({**GOOD, "id": "t-2", "mood": "sad"}),
         ":2: unknown key(s) mood; the keys are id, prompt, action, style"),
        (json.dumps({"id": "t-2", "prompt": "bows", "action": "bow"}),
         ":2: missing key(s) style; every line needs id, prompt, action, style"),
        (json.dumps({**GOOD, "id": "t-2", "prompt": " "}), ":2: 'prompt' must be a non-empty string"),
        (json.dumps({**GOOD, "id": "t-2", "action": "jump"}),
         ":2: unknown action 'jump'; use one of: " + ", ".join(ACTIONS)),
        (json.dumps({**GOOD, "id": "t-2", "action": "kick", "style": "angry"}),
         ":2: action 'kick' has no 'angry' clips in the Bandai data; use one of: normal"),
        (json.dumps({**GOOD, "action": "wave-left-hand", "style": "old"}),
         ":2: action 'wave-left-hand' has no 'old' clips in the Bandai data; use one of: normal, active, "
         "elderly, exhausted, feminine, masculine, youthful"),
        (json.dumps({**GOOD, "prompt": "a person bows again"}),
         ":2: duplicate id 't-1' (first on line 1); give every prompt its own id"),
    ],
)  # fmt: skip
def test_bad_lines_are_one_line_errors_with_file_and_line(tmp_path, second_line, message):
    path = _write(tmp_path, json.dumps(GOOD), second_line)
    with pytest.raises(ValueError) as e:
        load_prompt_set(path)
    assert str(e.value) == f"{path}{message}"
    assert "\n" not in str(e.value)


def test_empty_set_is_an_error(tmp_path):
    path = _write(tmp_path, "", "  ")
    with pytest.raises(ValueError) as e:
        load_prompt_set(path)
    keys = "id, prompt, action, style"
    assert str(e.value) == f"{path}: no prompts; write one JSON object per line with keys {keys}"
