"""A new user's data: the Bandai fixture clips on a Reallusion-CC-like rig (84 joints with fingers
and twist bones, 60 fps, see cc_rig.py), new action names, captions in the label file for some
clips and phrasings from a user file for others, the mapping written by `mlct skeleton-template`."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from cc_rig import EXPECTED_MAPPING, FINGERS, write_cc_rig

from mlct.cli import main
from mlct.data.bvh import (
    SkeletonMap,
    bvh_to_joints,
    forward_kinematics,
    local_transforms,
    read_bvh,
    resample,
    retarget,
)
from mlct.data.prepare import prepare

# CC file (under the source folder) <- Bandai fixture clip
CLIPS = {
    "takes/bow_deep_01.bvh": "dataset-1_bow_active_001.bvh",
    "takes/turn_left_01.bvh": "dataset-2_walk-turn-left_normal_001.bvh",
    "takes/more/hail_01.bvh": "dataset-2_wave-right-hand_exhausted_009.bvh",
}
LABELS = """file,action,style,caption
takes/bow_deep_01.bvh,greet-bow,energetic,A person bows deeply to greet someone.
takes/bow_deep_01.bvh,greet-bow,energetic,"Someone greets with a deep, quick bow."
turn_left_01.bvh,stroll-turn-left,relaxed,
takes/more/hail_01.bvh,hail-taxi,exhausted,A tired person hails a taxi with the right hand.
"""
PHRASINGS = """actions:
  stroll-turn-left: [strolls and turns to the left, ambles ahead and bears left]
styles:
  relaxed: [in a relaxed way, without hurry]
"""
MM = 1e-3


@pytest.fixture(scope="module")
def cc_data(tmp_path_factory, real_bvh_files) -> Path:
    root = tmp_path_factory.mktemp("cc")
    src = root / "my_bvh"
    by_name = {f.name: f for f in real_bvh_files}
    for rel, bandai in CLIPS.items():
        (src / rel).parent.mkdir(parents=True, exist_ok=True)
        write_cc_rig(by_name[bandai], src / rel)
    (root / "labels.csv").write_text(LABELS)
    (root / "phrasings.yaml").write_text(PHRASINGS)
    template = ["skeleton-template", str(src / "takes/bow_deep_01.bvh"), "--out", str(root / "cc_rig.json")]
    assert main(template) == 0
    return root


@pytest.fixture(scope="module")
def cc_corpus(cc_data) -> tuple[Path, dict]:
    out = cc_data / "corpus"
    report = prepare(cc_data / "my_bvh", out, cc_data / "labels.csv", workers=1,
                     skeleton=cc_data / "cc_rig.json", phrasings_file=cc_data / "phrasings.yaml")
    return out, report


def test_the_rig_is_unlike_bandais(cc_data, real_bvh_files):
    clip = read_bvh(cc_data / "my_bvh" / "takes/bow_deep_01.bvh")
    names = [j.name for j in clip.joints]
    assert 60 <= len(names) <= 100 and len(read_bvh(real_bvh_files[0]).joints) == 22
    assert round(clip.fps) == 60
    assert sum("Twist" in n for n in names) == 18  # 16 on the limbs, 2 in the neck
    assert sum(any(f in n for f in FINGERS) and "Toe" not in n for n in names) == 30
    assert not set(names) & {j.name for j in read_bvh(real_bvh_files[0]).joints}


def test_skeleton_template_guesses_the_rig(cc_data):
    doc = json.loads((cc_data / "cc_rig.json").read_text())
    assert doc["joints"] == EXPECTED_MAPPING
    assert (doc["unit_to_metres"], doc["up_axis"]) == (0.01, "y")


def test_converted_joints_equal_the_bandai_clips_within_a_tenth_of_a_mm(cc_data, real_bvh_files):
    smap = SkeletonMap.load(cc_data / "cc_rig.json")
    by_name = {f.name: f for f in real_bvh_files}
    for rel, bandai in CLIPS.items():
        ours, theirs = bvh_to_joints(cc_data / "my_bvh" / rel, smap=smap), bvh_to_joints(by_name[bandai])
        assert ours.shape == theirs.shape
        assert np.abs(ours - theirs).max() < 0.1 * MM, rel


def test_twist_bones_between_mapped_joints_are_composed(cc_data, real_bvh_files):
    """The right arm's twist bones sit between shoulder, elbow and wrist: drop their rotations
    from the forward kinematics and the wrist lands centimetres away; composed, it lands on
    Bandai's (the test above)."""
    clip = read_bvh(cc_data / "my_bvh" / "takes/bow_deep_01.bvh")
    smap = SkeletonMap.load(cc_data / "cc_rig.json")
    quats, trans = local_transforms(clip)
    for name in ("CC_Base_R_UpperarmTwist01", "CC_Base_R_ForearmTwist01"):
        quats[:, clip.index(name)] = (0.0, 0.0, 0.0, 1.0)
    quats, trans = resample(quats, trans, clip.fps, 20)
    without = retarget(clip, forward_kinematics([j.parent for j in clip.joints], quats, trans), smap)
    theirs = bvh_to_joints(real_bvh_files[0])
    miss = np.linalg.norm(without - theirs, axis=-1).max(axis=0)
    assert miss[-1] > 50 * MM  # r_wrist
    assert miss[:-1].max() < 0.1 * MM  # nothing else hangs below those twist bones


def test_every_clip_converts_into_the_bandai_corpus_motion(cc_corpus, tiny_corpus):
    out, report = cc_corpus
    assert (report["clips_found"], report["clips_converted"], report["skipped"]) == (3, 3, [])
    assert report["skeletons"] == {"cc_rig": 3}
    assert report["per_action"] == {"greet-bow": 1, "hail-taxi": 1, "stroll-turn-left": 1}
    pairs = {Path(rel).stem: Path(bandai).stem for rel, bandai in CLIPS.items()}
    for ours, bandai in pairs.items():
        for prefix in ("", "M"):
            a = np.load(out / "new_joints" / f"{prefix}{ours}_00.npy")
            b = np.load(tiny_corpus / "new_joints" / f"{prefix}{bandai}_00.npy")
            assert a.shape == b.shape and np.abs(a - b).max() < 0.1 * MM, (prefix, ours)


def _captions(out: Path, motion: str) -> list[str]:
    return [ln.split("#")[0] for ln in (out / "texts" / f"{motion}.txt").read_text().splitlines()]


def test_captions_are_used_as_given_and_mirrored_with_left_and_right_swapped(cc_corpus):
    out, _ = cc_corpus
    assert _captions(out, "bow_deep_01_00") == ["A person bows deeply to greet someone.",
                                                "Someone greets with a deep, quick bow."]
    assert _captions(out, "Mbow_deep_01_00") == _captions(out, "bow_deep_01_00")
    assert _captions(out, "hail_01_00") == ["A tired person hails a taxi with the right hand."]
    assert _captions(out, "Mhail_01_00") == ["A tired person hails a taxi with the left hand."]
    actions = {r["id"]: r["action"] for r in json.loads((out / "labels.json").read_text())}
    assert actions["hail_01_00"] == actions["Mhail_01_00"] == "hail-taxi"


def test_captions_from_user_phrasings_for_a_clip_without_one(cc_corpus):
    out, _ = cc_corpus
    caps = _captions(out, "turn_left_01_00")
    assert len(caps) == 3
    for c in caps:
        assert "strolls and turns to the left" in c or "ambles ahead and bears left" in c
        assert "in a relaxed way" in c.lower() or "without hurry" in c.lower()
    mirrored = _captions(out, "Mturn_left_01_00")
    assert len(mirrored) == 3 and all("right" in c and "left" not in c for c in mirrored)
    actions = {r["id"]: r["action"] for r in json.loads((out / "labels.json").read_text())}
    assert actions["Mturn_left_01_00"] == "stroll-turn-right"


def test_without_a_mapping_the_rig_is_named_unknown(cc_data, tmp_path):
    with pytest.raises(ValueError) as e:
        prepare(cc_data / "my_bvh", tmp_path / "c", cc_data / "labels.csv", workers=1,
                phrasings_file=cc_data / "phrasings.yaml")
    reason = (
        "unknown skeleton: the closest shipped mapping, bandai, finds no joint for any of the 22 SMPL "
        "joints; write a mapping with `mlct skeleton-template CLIP.bvh --out my_rig.json` and pass "
        "--skeleton my_rig.json"
    )
    assert str(e.value) == f"0 of 3 clips converted: takes/bow_deep_01.bvh and 2 more: {reason}"
    assert not (tmp_path / "c").exists()
