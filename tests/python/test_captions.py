from __future__ import annotations

import fnmatch
import gzip
import json
import random
import tomllib
from pathlib import Path

import pytest

from mlct.data.captions import (
    ACTIONS,
    BUILTIN,
    STYLES,
    MissingPhrasings,
    caption,
    captions_for,
    load_phrasings,
    mirror_action,
    read_phrasings,
    swap_left_right,
)

ROOT = Path(__file__).resolve().parents[2]
REFERENCE = ROOT / "tests" / "fixtures" / "captions" / "bandai_reference.json.gz"


def test_phrasings_data_gives_the_captions_the_python_tables_gave():
    ref = json.loads(gzip.open(REFERENCE, "rt").read())
    assert len(ref) == len(ACTIONS) * len(STYLES) * 4 == 1900
    for key, expected in ref.items():
        seed, clip_id = key.split("|", 1)
        _, action, style = clip_id.split("_")[:3]
        assert captions_for(clip_id, action, style, 3, int(seed)) == expected, key


def test_mirror_actions_are_the_bandai_pairs():
    old_table = {
        "walk-left": "walk-right", "walk-right": "walk-left", "walk-turn-left": "walk-turn-right",
        "walk-turn-right": "walk-turn-left", "wave-left-hand": "wave-right-hand",
        "wave-right-hand": "wave-left-hand", "raise-up-left-hand": "raise-up-right-hand",
        "raise-up-right-hand": "raise-up-left-hand",
    }
    assert {a: mirror_action(a) for a in ACTIONS} == {a: old_table.get(a, a) for a in ACTIONS}
    assert mirror_action("turn_left") == "turn_right"
    assert swap_left_right("Left foot first, then the right hand; leftover") == (
        "Right foot first, then the left hand; leftover"
    )


def _write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_user_phrasings_add_actions_and_styles_and_reword_builtin_ones(tmp_path):
    yaml_file = _write(tmp_path, "p.yaml", """
actions:
  forward-jumps: [jumps forward, leaps ahead with both feet]
  bow: [bows very deeply]
styles:
  sleepy: [sleepily, drowsily]
  heavy: {how: [heavily], who: [heavy]}
""")
    ph = load_phrasings(yaml_file)
    assert ph.actions["forward-jumps"] == ["jumps forward", "leaps ahead with both feet"]
    assert ph.actions["bow"] == ["bows very deeply"]  # replaces the built-in entry
    assert ph.actions["walk"] == BUILTIN.actions["walk"]  # the others stay
    assert ph.styles["sleepy"] == {"how": ["sleepily", "drowsily"], "who": [""]}
    assert ph.styles["heavy"] == {"how": ["heavily"], "who": ["heavy"]}
    caps = captions_for("clip_00", "forward-jumps", "sleepy", 3, 0, ph)
    assert len(caps) == 3 and all(("jumps forward" in c or "leaps ahead" in c) for c in caps)
    assert all(("sleepily" in c.lower() or "drowsily" in c.lower()) for c in caps)
    json_file = _write(tmp_path, "p.json", json.dumps({"actions": {"sit-down": ["sits down"]}}))
    assert load_phrasings(json_file).actions["sit-down"] == ["sits down"]
    assert "sit-down" not in ACTIONS  # the built-in tables are not touched


def test_a_label_without_phrasings_is_named():
    with pytest.raises(MissingPhrasings, match=r"^no phrasings for action 'forward-jumps' \(built-in\)$"):
        caption("forward-jumps", "normal", random.Random(0))


@pytest.mark.parametrize("name, text, message", [
    ("p.yaml", "actions: [a, b]\n", "{p}: actions and styles must each map a label to its phrasings"),
    ("p.yaml", "actions:\n  jump: jumps\n", "{p}: actions.jump must be a non-empty list of strings"),
    ("p.yaml", "actions:\n  jump: []\n", "{p}: actions.jump must be a non-empty list of strings"),
    ("p.yaml", "actions:\n  jump: [yes]\n", "{p}: actions.jump must be a non-empty list of strings"),
    ("p.yaml", "actions:\n  jump: ['jumps #1']\n",
     "{p}: actions.jump has 'jumps #1': phrasings cannot contain '#' or a line break"),
    ("p.yaml", "verbs:\n  jump: [jumps]\n", "{p}: unknown key(s) verbs; the keys are actions, styles"),
    ("p.yaml", "styles:\n  heavy: {how: [heavily], whom: [x]}\n",
     "{p}: styles.heavy must be a list of manner words or {how: [...], who: [...]}"),
    ("p.yaml", "actions:\n  jump: [jumps\n",
     "{p}: not valid YAML (line 3: expected ',' or ']', but got '<stream end>')"),
    ("p.json", '{"actions": {"jump": ["jumps"],}}', "{p}: not valid JSON (line 1: Expecting property name "
     "enclosed in double quotes)"),
    ("p.txt", "", "{p}: phrasings must be a .json, .yaml or .yml file"),
])
def test_bad_phrasings_files_give_one_line(tmp_path, name, text, message):
    p = _write(tmp_path, name, text)
    with pytest.raises(ValueError) as e:
        read_phrasings(p)
    assert str(e.value) == message.replace("{p}", str(p))


def test_missing_phrasings_file_is_named(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"nope.yaml: no such phrasings file$"):
        read_phrasings(tmp_path / "nope.yaml")


def test_package_data_ships_every_data_file():
    """The phrasings and the skeleton mappings are read at run time: an installed package
    (not only a checkout) must carry them."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    patterns = config["tool"]["setuptools"]["package-data"]["mlct"]
    pkg = ROOT / "python" / "mlct"
    data = [p.relative_to(pkg).as_posix() for p in pkg.rglob("*") if p.suffix in (".json", ".yaml", ".yml")]
    assert "data/phrasings.json" in data and "data/skeletons/bandai.json" in data
    for rel in data:
        assert any(fnmatch.fnmatch(rel, pat) and rel.count("/") == pat.count("/") for pat in patterns), rel
