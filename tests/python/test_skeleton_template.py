"""`mlct skeleton-template` on the hierarchies of common rigs, written out joint by joint."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mlct.cli import main
from mlct.data.bvh import UNMAPPED, BVHClip, SkeletonMap, parse_bvh, read_bvh
from mlct.data.skeleton_template import guess, name_tokens, side_of

SIDES = {"l": 1.0, "r": -1.0}


def _axes(up: str, lat: float, height: float, fwd: float) -> tuple[float, float, float]:
    return (lat, height, fwd) if up == "y" else (lat, -fwd, height)  # Z-up right-handed


def humanoid(names: dict, up: str = "y", scale: float = 1.0, extras=()) -> BVHClip:
    return parse_bvh(humanoid_text(names, up, scale, extras))


def humanoid_text(names: dict, up: str = "y", scale: float = 1.0, extras=()) -> str:
    """A BVH of a standing rig (centimetres times `scale`) with the given joint names: `names` has
    root (optional), pelvis, spine and neck (lists), head, and per side s: s_collar (optional),
    s_shoulder, s_elbow, s_wrist, s_hip_parent (optional), s_hip, s_knee, s_ankle, s_toe
    (optional); `extras` are (name, parent name, (lateral, up, forward)) bones such as fingers."""
    joints: list[tuple[str, str | None, tuple]] = []

    def add(name, parent, lat, height, fwd):
        if name:
            joints.append((name, parent, _axes(up, lat * scale, height * scale, fwd * scale)))
        return name or parent

    top = add(names.get("root"), None, 0, 0, 0)
    pelvis = add(names["pelvis"], top if names.get("root") else None, 0, 95, 0)
    chest = pelvis
    for n in names["spine"]:
        chest = add(n, chest, 0, 12, 0)
    neck = chest
    for n in names["neck"]:
        neck = add(n, neck, 0, 8, 0)
    add(names["head"], neck, 0, 8, 0)
    for s, x in SIDES.items():
        c = add(names.get(f"{s}_collar"), chest, 3 * x, 8, 0)
        c = add(names[f"{s}_shoulder"], c, 12 * x, 0, 0)
        c = add(names[f"{s}_elbow"], c, 27 * x, 0, 0)
        add(names[f"{s}_wrist"], c, 26 * x, 0, 0)
        h = add(names.get(f"{s}_hip_parent"), pelvis, 4 * x, -3, 0)
        h = add(names[f"{s}_hip"], h, 5 * x, -5, 0)
        h = add(names[f"{s}_knee"], h, 0, -42, 0)
        h = add(names[f"{s}_ankle"], h, 0, -42, 0)
        add(names.get(f"{s}_toe"), h, 0, -6, 12)
    for name, parent, (lat, height, fwd) in extras:
        add(name, parent, lat, height, fwd)
    return _bvh_text(joints)


def _bvh_text(joints: list[tuple[str, str | None, tuple]]) -> str:
    kids: dict[str | None, list] = {}
    for name, parent, off in joints:
        kids.setdefault(parent, []).append((name, off))
    lines = ["HIERARCHY"]

    def emit(name, off, depth):
        pad = "  " * depth
        lines.append(f"{pad}{'ROOT' if depth == 0 else 'JOINT'} {name}")
        lines.append(pad + "{")
        lines.append(f"{pad}  OFFSET {off[0]} {off[1]} {off[2]}")
        lines.append(f"{pad}  CHANNELS {6 if depth == 0 else 3} "
                     f"{'Xposition Yposition Zposition ' if depth == 0 else ''}Zrotation Xrotation Yrotation")
        for k, o in kids.get(name, []):
            emit(k, o, depth + 1)
        if not kids.get(name):
            lines.extend([f"{pad}  End Site", pad + "  {", f"{pad}    OFFSET 0 1 0", pad + "  }"])
        lines.append(pad + "}")

    (root, off), = kids[None]
    emit(root, off, 0)
    n_channels = 3 * len(joints) + 3
    lines += ["MOTION", "Frames: 2", "Frame Time: 0.0333333"] + [" ".join(["0"] * n_channels)] * 2
    return "\n".join(lines) + "\n"


def _fingers(hand: str, names: list[str], along: float) -> list:
    """Chains of finger bones below `hand` (names in order, each the parent of the next within a finger)."""
    out = []
    for chain in names:
        parent = hand
        for n in chain:
            out.append((n, parent, (along * 3, 0, 1)))
            parent = n
    return out


ROLE_TO_SMPL = {"collar": "collar", "shoulder": "shoulder", "elbow": "elbow", "wrist": "wrist", "hip": "hip",
                "knee": "knee", "ankle": "ankle", "toe": "foot"}
MIXAMO_LIMBS = {"collar": "{side}Shoulder", "shoulder": "{side}Arm", "elbow": "{side}ForeArm",
                "wrist": "{side}Hand", "hip": "{side}UpLeg", "knee": "{side}Leg", "ankle": "{side}Foot",
                "toe": "{side}ToeBase"}
UNREAL_LIMBS = {"collar": "clavicle_{side}", "shoulder": "upperarm_{side}", "elbow": "lowerarm_{side}",
                "wrist": "hand_{side}", "hip": "thigh_{side}", "knee": "calf_{side}", "ankle": "foot_{side}",
                "toe": "ball_{side}"}
FINGER_NAMES = ("Thumb", "Index", "Middle", "Ring", "Pinky")


def limbs(patterns: dict[str, str], words: tuple[str, str] = ("Left", "Right"), prefix: str = "") -> dict:
    """Per-side joint names: each role's pattern with {side} as the rig's word for left and right."""
    return {f"{s}_{role}": prefix + pat.format(side=word) for s, word in zip("lr", words, strict=True)
            for role, pat in patterns.items()}


def mixamo(prefix: str = "mixamorig:", scale: float = 1.0) -> BVHClip:
    m = prefix
    names = {"pelvis": f"{m}Hips", "spine": [f"{m}Spine", f"{m}Spine1", f"{m}Spine2"], "neck": [f"{m}Neck"],
             "head": f"{m}Head"} | limbs(MIXAMO_LIMBS, prefix=m)
    extras = [(f"{m}HeadTop_End", f"{m}Head", (0, 18, 0))]
    for s, side in (("l", "Left"), ("r", "Right")):
        extras += [(f"{m}{side}Toe_End", f"{m}{side}ToeBase", (0, 0, 8))]
        chains = [[f"{m}{side}Hand{f}{k}" for k in range(1, 5)] for f in FINGER_NAMES]
        extras += _fingers(f"{m}{side}Hand", chains, SIDES[s])
    return humanoid(names, scale=scale, extras=extras)


def unreal(spines: int = 3, necks: int = 1) -> BVHClip:
    """The Unreal mannequin (UE4: spine_01-03, neck_01; UE5: spine_01-05, neck_01-02), Z up."""
    names = {"root": "root", "pelvis": "pelvis", "spine": [f"spine_0{k}" for k in range(1, spines + 1)],
             "neck": [f"neck_0{k}" for k in range(1, necks + 1)], "head": "head"}
    names |= limbs(UNREAL_LIMBS, ("l", "r"))
    extras = [("ik_foot_root", "root", (0, 0, 0)), ("ik_hand_root", "root", (0, 0, 0)),
              ("ik_hand_gun", "ik_hand_root", (0, 100, 0))]
    for s, x in SIDES.items():
        extras += [(f"ik_foot_{s}", "ik_foot_root", (x * 10, 8, 0)),
                   (f"ik_hand_{s}", "ik_hand_gun", (x * 40, 0, 0)),
                   (f"upperarm_twist_01_{s}", f"upperarm_{s}", (x * 10, 0, 0)),
                   (f"lowerarm_twist_01_{s}", f"lowerarm_{s}", (x * 14, 0, 0)),
                   (f"thigh_twist_01_{s}", f"thigh_{s}", (0, -20, 0)),
                   (f"calf_twist_01_{s}", f"calf_{s}", (0, -20, 0))]
        chains = [[f"{f.lower()}_0{k}_{s}" for k in range(1, 4)] for f in FINGER_NAMES]
        extras += _fingers(f"hand_{s}", chains, x)
    return humanoid(names, up="z", extras=extras)


def cmu() -> BVHClip:
    """The CMU mocap BVH conversion: hip joints between Hips and the legs, LowerBack, Neck1."""
    names = {"pelvis": "Hips", "spine": ["LowerBack", "Spine", "Spine1"], "neck": ["Neck", "Neck1"],
             "head": "Head"} | limbs(MIXAMO_LIMBS) | limbs({"hip_parent": "{side}HipJoint"}, ("L", "R"))
    extras = []
    for (x, side) in ((1.0, "Left"), (-1.0, "Right")):
        extras += [(f"{side}FingerBase", f"{side}Hand", (x * 2, 0, 0)),
                   (f"{side}HandIndex1", f"{side}FingerBase", (x * 2, 0, 0)),
                   (f"{side[0]}Thumb", f"{side}Hand", (x, 0, 2))]
    return humanoid(names, extras=extras)


def _mapping(names: dict, spine1: str, spine2: str | dict, spine3: str, neck: str) -> dict:
    out = {"pelvis": names["pelvis"], "spine1": spine1, "spine2": spine2, "spine3": spine3, "neck": neck,
           "head": names["head"]}
    for s in "lr":
        out |= {f"{s}_{smpl}": names[f"{s}_{role}"] for role, smpl in ROLE_TO_SMPL.items()}
    return out


def test_name_tokens_and_sides_across_naming_schemes():
    assert name_tokens("mixamorig:LeftUpLeg") == ["left", "up", "leg"]
    assert name_tokens("CC_Base_L_Thigh") == ["cc", "base", "l", "thigh"]
    assert name_tokens("LHipJoint") == ["l", "hip", "joint"]
    assert name_tokens("upperarm_twist_01_l") == ["upperarm", "twist", "01", "l"]
    names = ("Hand_L", "hand_r", "RightHand", "CC_Base_L_Hand", "Bip01 R Hand", "Head")
    assert [side_of(n) for n in names] == ["l", "r", "r", "l", "r", None]


def test_mixamo_guess_is_the_shipped_mixamo_mapping():
    clip = mixamo()
    assert len(clip.joints) == 65
    g = guess(clip)
    assert g.joints == SkeletonMap.load("mixamo").joints
    assert (g.unit_to_metres, g.up_axis) == (0.01, "y")


def test_bandai_guess_is_the_shipped_bandai_mapping(real_bvh_files):
    g = guess(read_bvh(real_bvh_files[0]))
    shipped = SkeletonMap.load("bandai").joints
    assert g.joints["spine2"]["lerp"] == shipped["spine2"]["lerp"]
    assert {k: v for k, v in g.joints.items() if k != "spine2"} == {
        k: v for k, v in shipped.items() if k != "spine2"}
    assert (g.unit_to_metres, g.up_axis) == (0.01, "y")


@pytest.mark.parametrize("spines, necks, spine2", [(3, 1, "spine_02"), (5, 2, "spine_03")])
def test_unreal_mannequin_z_up_with_twist_and_ik_bones(spines, necks, spine2):
    g = guess(unreal(spines, necks))
    names = {"pelvis": "pelvis", "head": "head"} | limbs(UNREAL_LIMBS, ("l", "r"))
    assert g.joints == _mapping(names, "spine_01", spine2, f"spine_0{spines}", "neck_01")
    assert (g.unit_to_metres, g.up_axis) == (0.01, "z")


def test_cmu_hip_joints_and_two_neck_bones():
    g = guess(cmu())
    names = {"pelvis": "Hips", "head": "Head"} | limbs(MIXAMO_LIMBS)
    assert g.joints == _mapping(names, "LowerBack", "Spine", "Spine1", "Neck")


@pytest.mark.parametrize("scale, unit", [(1.0, 0.01), (0.01, 1.0), (10.0, 0.001), (1 / 2.54, 0.0254),
                                         (1 / 5.64, None)])
def test_units_from_the_leg_length(scale, unit):
    """Centimetres, metres, millimetres, inches; and no guess where no unit gives human legs (the
    CMU conversion's unit of 5.64 cm)."""
    assert guess(mixamo(prefix="", scale=scale)).unit_to_metres == unit


def _no_collars_no_toes(tmp_path):
    names = {"pelvis": "Hips", "spine": ["Chest"], "neck": [], "head": "Head"} | limbs(
        {k: v for k, v in MIXAMO_LIMBS.items() if k not in ("collar", "toe")})
    bvh = tmp_path / "plain.bvh"
    bvh.write_text(humanoid_text(names))
    return bvh


def test_joints_it_cannot_place_are_marked_and_listed(tmp_path, capsys):
    bvh = _no_collars_no_toes(tmp_path)
    out = tmp_path / "plain_rig.json"
    assert main(["skeleton-template", str(bvh), "--out", str(out)]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert printed[0] == (
        f"wrote {out}: 17 of 22 SMPL joints mapped; units: centimetres (unit_to_metres 0.01; legs 0.84 m); "
        "up axis: y"
    )
    assert printed[2] == (
        f"not mapped: l_foot, r_foot, neck, l_collar, r_collar: fill in each '?' in {out} "
        "(its bvh_joints lists the file's joints)"
    )
    doc = json.loads(out.read_text())
    todo = [k for k, v in doc["joints"].items() if v == UNMAPPED]
    assert todo == ["l_foot", "r_foot", "neck", "l_collar", "r_collar"]
    gap = "the rig has no joint here"
    assert doc["joints"]["spine1"] == {"lerp": ["Hips", "Chest", 0.3333], "why": gap}
    assert doc["joints"]["spine2"] == {"lerp": ["Hips", "Chest", 0.6667], "why": gap}
    assert doc["bvh_joints"] == [j.name for j in read_bvh(bvh).joints]
    with pytest.raises(ValueError) as e:
        SkeletonMap.load(out)
    assert str(e.value) == (
        f"{out}: l_foot, r_foot, neck, l_collar, r_collar still marked '?': set each to a BVH joint name "
        "(the file's bvh_joints lists them)"
    )


def test_template_is_not_written_over_an_existing_file(tmp_path, real_bvh_files, capsys):
    out = tmp_path / "mine.json"
    out.write_text("{}")
    assert main(["skeleton-template", str(real_bvh_files[0]), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"mlct skeleton-template: error: {out}: exists; pass --force to overwrite it"
    assert out.read_text() == "{}"
    assert main(["skeleton-template", str(real_bvh_files[0]), "--out", str(out), "--force"]) == 0
    printed = capsys.readouterr().out
    assert "note: the shipped mapping bandai fits" in printed and "not mapped: none" in printed
    assert SkeletonMap.load(out).joints["l_wrist"] == "Hand_L"


def test_template_of_a_malformed_bvh_names_file_and_line(tmp_path, capsys):
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 zero\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0\n")
    assert main(["skeleton-template", str(bad), "--out", str(tmp_path / "x.json")]) == 2
    assert capsys.readouterr().err.strip() == (
        f"mlct skeleton-template: error: {bad}: line 4: malformed HIERARCHY (could not convert string to "
        "float: 'zero')"
    )


def test_our_rotation_only_bvh_maps_onto_itself_and_reads_back(tmp_path):
    """A cleaned motion's BVH (branch joints under pelvis and spine3) guesses every SMPL joint as
    the joint of its own name, and converts back onto the motion written."""
    from test_motion_io import NAMES, PARENTS, rigid_motion

    from mlct.data.bvh import bvh_to_joints
    from mlct.inference.cleanup import cleanup
    from mlct.motion_io import write_bvh

    joints = cleanup(rigid_motion(frames=30).astype(np.float64))
    bvh = tmp_path / "ours.bvh"
    write_bvh(bvh, joints, 20.0, NAMES, PARENTS, rotation_only=True)
    out = tmp_path / "ours_rig.json"
    assert main(["skeleton-template", str(bvh), "--out", str(out)]) == 0
    rig = SkeletonMap.load(out)
    assert rig.joints == {n: n for n in NAMES} and rig.unit_to_metres == 1.0
    back = bvh_to_joints(bvh, fps=20.0, smap=rig)
    assert np.linalg.norm(back - joints, axis=-1).max() < 1e-5
