"""The planner (mlct.inference.plan), its lexicon (mlct.inference.plan_lexicon), `mlct plan` and the
frozen plan sets: sequences, layers, seconds, unknown actions named with the nearest known one, a
user's own label made known by its phrasing, and the shipped lexicon and vectors up to date."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import pytest

from mlct.cli import main
from mlct.data.captions import BUILTIN, Phrasings
from mlct.eval.plan_bench import planned_as, read_jsonl
from mlct.eval.prompt_sets import ACTIONS, prompt_set_sha256
from mlct.inference.plan import MAX_TOTAL_S, lexicon_of, plan
from mlct.inference.plan_lexicon import build_lexicon, read_lexicon, styles_of, write_lexicon

ROOT = Path(__file__).resolve().parents[2]
MODELS = ROOT / "public" / "models"
FROZEN_SHA256 = {
    "oov": "177095e470a00ab35d91e0916ad73badbadaa4b7cbc29419f614a840d302a16c",
    "compositional": "1ad62a2230967696b27099fc3698c5c31a355c88962c11a98aaa7a8ce4cf870d",
    "plan-dev-oov": "752503c18dc1d5c1cfaebbc26e4085321cae042d4633846162d302e19cd1750d",
    "plan-dev-compositional": "4a912c547359090886d974f467d9ba05eaa00310f8fd134cdc8de18357a35b26",
}
LAYERS = ("arms", "left_arm", "right_arm")


@pytest.fixture(scope="module")
def lex():
    return lexicon_of(read_lexicon(MODELS))


def actions_of(p: dict) -> list[tuple[str, str, bool]]:
    return [(s["action"], s["layer"], s["known"]) for s in p["segments"]]


@pytest.mark.parametrize("name", list(FROZEN_SHA256))
def test_plan_sets_are_frozen_and_well_formed(name):
    assert prompt_set_sha256(name) == FROZEN_SHA256[name], f"tests/prompts/{name}.jsonl is frozen"
    rows = read_jsonl(name)
    assert len(rows) >= (100 if "dev" not in name else 40)
    assert len({r["id"] for r in rows}) == len(rows) and len({r["prompt"].lower() for r in rows}) == len(rows)
    for r in rows:
        if "plan" in r:
            assert 2 <= len(r["plan"]) <= 3, r
            for item in r["plan"]:
                action, _, layer = item.partition("@")
                assert item == "?" or (action in ACTIONS and (not layer or layer in LAYERS)), item
        else:
            assert set(r) == {"id", "prompt", "unknown"} and r["unknown"]


def test_a_sequence_in_order_with_typical_lengths(lex):
    p = plan("a person walks forward, turns left, then waves", lex)
    assert actions_of(p) == [
        ("walk", "whole", True), ("walk-turn-left", "whole", True), ("wave-right-hand", "whole", True)
    ]  # fmt: skip
    typical = lex.raw["typical_seconds"]
    assert [s["seconds"] for s in p["segments"]] == [
        typical[a] for a in ("walk", "walk-turn-left", "wave-right-hand")
    ]
    starts = [s["start"] for s in p["segments"]]
    assert starts == [0.0, typical["walk"], round(typical["walk"] + typical["walk-turn-left"], 1)]
    assert p["unknown"] == [] and p["seconds"] == round(sum(s["seconds"] for s in p["segments"]), 1)


def test_before_after_and_twice_put_parts_in_time_order(lex):
    assert planned_as(plan("before bowing, a man walks forward", lex)) == ["walk", "bow"]
    assert planned_as(plan("a person waves after walking forward", lex)) == ["walk", "wave-right-hand"]
    assert planned_as(plan("a man kicks twice and then bows", lex)) == ["kick", "kick", "bow"]
    assert planned_as(plan("a fighter throws a punch, then a kick", lex)) == ["punch", "kick"]


def test_a_gesture_at_the_same_time_rides_on_the_locomotion(lex):
    for prompt in (
        "a man walks while waving the right hand",
        "waving his right hand, a man walks",  # no simultaneity word: one after the other
    ):
        p = plan(prompt, lex)
        if "while" in prompt:
            walk, wave = p["segments"]
            assert (walk["action"], walk["layer"], wave["action"], wave["layer"]) == (
                "walk", "whole", "wave-right-hand", "right_arm"
            )  # fmt: skip
            assert (wave["start"], wave["seconds"]) == (walk["start"], walk["seconds"])
            assert p["seconds"] == walk["seconds"]
        else:
            assert planned_as(p) == ["wave-right-hand", "walk"]
    assert planned_as(plan("while walking forward, a kid waves both hands", lex)) == [
        "walk",
        "wave-both-hands@arms",
    ]
    assert planned_as(plan("a person walks forward waving", lex)) == ["walk", "wave-right-hand@right_arm"]
    assert planned_as(plan("a man walks while turning left", lex)) == ["walk-turn-left"]


def test_unknown_actions_are_named_with_the_nearest_known_one(lex):
    p = plan("a person walks forward and then sits down on a chair", lex)
    assert actions_of(p) == [("walk", "whole", True), ("bow", "whole", False)]
    assert p["unknown"] == ["sit"] and p["segments"][1]["unknown"] == ["sit"]
    assert plan("a person does a cartwheel", lex)["unknown"] == ["cartwheel"]
    assert plan("someone climbs a ladder", lex)["unknown"] == ["climb", "ladder"]
    assert plan("a person throws a ball", lex)["unknown"] == ["throw"]
    assert plan("a boxer throws a punch", lex)["unknown"] == []  # the same verb, a known action
    assert plan("an elderly woman gets up from her armchair", lex)["unknown"] == ["get up"]


def test_a_prompt_without_any_action_word_is_not_passed_off_as_known(lex):
    for prompt in ("", "a bowl of soup on a table", "!!!"):
        p = plan(prompt, lex)
        assert [s["known"] for s in p["segments"]] == [False] and p["unknown"] == []


def test_asked_seconds_and_the_60_second_limit(lex):
    p = plan("walk for 3 seconds, then run for 2.5 s", lex)
    assert [s["seconds"] for s in p["segments"]] == [3.0, 2.5]
    assert [s["seconds"] for s in plan("walk for 50 seconds", lex)["segments"]] == [9.8]  # a segment's most
    many = plan(
        "walk, run, dash, walk, run, dash, walk, run, dash, walk for 9 seconds, bow for 9 seconds", lex
    )
    assert many["seconds"] <= MAX_TOTAL_S and all(s["seconds"] >= 1.0 for s in many["segments"])
    assert len(plan("kick 20 times", lex)["segments"]) == 10


def test_styles_are_spelled_as_the_action_s_dataset_spells_them(lex):
    assert [s["style"] for s in plan("an old man bows, then walks", lex)["segments"]] == ["old", "elderly"]
    assert plan("a happy person punches", lex)["segments"][0]["style"] == "normal"  # punch: normal only
    assert plan("a tired woman waves the left hand", lex)["segments"][0]["style"] == "exhausted"


def test_a_user_label_is_known_by_its_phrasing():
    vocabulary_verbs = ["jump jumping jumps +", "walk walking walks +", "wave waving waves +"]
    user = Phrasings((), {"forward-jumps": ["jumps forward", "leaps ahead"]}, {}, "user")
    styles = {"walk": ["normal"], "forward-jumps": ["normal"]}
    seconds = {"walk": 4.0, "forward-jumps": 2.0}
    before = lexicon_of(build_lexicon(BUILTIN, {"walk": ["normal"]}, seconds, verbs=vocabulary_verbs))
    after = lexicon_of(build_lexicon(BUILTIN.merged(user), styles, seconds, verbs=vocabulary_verbs))
    assert plan("a person jumps forward", before)["unknown"] == ["jump"]
    p = plan("a person jumps forward", after)
    assert actions_of(p) == [("forward-jumps", "whole", True)] and p["segments"][0]["seconds"] == 2.0
    with pytest.raises(ValueError, match="no training motions of forward-jumps"):
        build_lexicon(BUILTIN.merged(user), styles, {"walk": 4.0}, verbs=vocabulary_verbs)


def test_write_and_read_the_lexicon_listed_in_the_manifest(tmp_path):
    models, data = tmp_path / "models", tmp_path / "data"
    models.mkdir(), data.mkdir()
    shutil.copy(MODELS / "manifest.json", models / "manifest.json")
    actions = styles_of(json.loads((models / "manifest.json").read_text()))
    rows = [{"action": a, "split": "train", "frames": 40 + 10 * k} for a in actions for k in range(3)]
    (data / "labels.json").write_text(json.dumps(rows))
    path = write_lexicon(models, data)
    entry = json.loads((models / "manifest.json").read_text())["plan"]
    assert entry == {
        "file": path.name,
        "bytes": path.stat().st_size,
        "sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
    }
    lexicon = read_lexicon(models)
    assert lexicon["typical_seconds"]["walk"] == 2.5  # the median, 50 frames at 20 fps
    path.write_text(path.read_text().replace('"walk"', '"welk"', 1))
    with pytest.raises(ValueError, match="does not match the manifest's sha256"):
        read_lexicon(models)


def test_the_shipped_lexicon_is_what_the_builder_makes():
    if not (ROOT / "data" / "bandai-hml" / "labels.json").is_file():
        pytest.skip("the corpus (data/bandai-hml) is not prepared")
    from mlct.inference.plan_lexicon import typical_seconds

    manifest = json.loads((MODELS / "manifest.json").read_text())
    styles = styles_of(manifest)
    rebuilt = build_lexicon(BUILTIN, styles, typical_seconds(ROOT / "data" / "bandai-hml", list(styles)))
    assert read_lexicon(MODELS) == rebuilt, "rebuild it: mlct plan --rebuild-lexicon"


def test_the_vectors_are_the_planner_s_current_plans(lex):
    vectors = json.loads((ROOT / "tests" / "vectors" / "plan.json").read_text(encoding="utf-8"))
    assert (
        vectors["meta"]["lexicon_sha256"]
        == json.loads((MODELS / "manifest.json").read_text())["plan"]["sha256"]
    )
    stale = [v["prompt"] for v in vectors["plans"] if plan(v["prompt"], lex) != v]
    assert stale == [], "rewrite them: python -m mlct_export.plan_vectors"


def test_mlct_plan_prints_the_plan_as_json(capsys):
    assert main(["plan", "a person walks forward and then waves"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) >= {"segments", "unknown"}
    assert [set(s) >= {"text", "action", "style", "seconds", "known", "layer"} for s in out["segments"]] == [
        True,
        True,
    ]
    assert main(["plan"]) == 2
    assert capsys.readouterr().err.strip() == (
        'mlct plan: error: give a prompt, e.g. mlct plan "a person walks forward and then waves"'
    )
