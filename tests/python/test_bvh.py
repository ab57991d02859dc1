from __future__ import annotations

import json

import numpy as np
import pytest

from mlct.data.bvh import (
    SKELETON_DIR,
    BVHError,
    SkeletonMap,
    bvh_to_joints,
    detect_map,
    forward_kinematics,
    local_transforms,
    parse_bvh,
    read_bvh,
    resample,
)
from mlct.data.skeleton import SMPL22

TWO_JOINTS = """HIERARCHY
ROOT hip
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT knee
  {
    OFFSET 0 -10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 -10 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.5
1 2 3 0 0 0 0 0 0
0 0 0 90 0 0 0 0 0
"""


def test_fk_on_handwritten_file():
    clip = parse_bvh(TWO_JOINTS)
    q, t = local_transforms(clip)
    pos = forward_kinematics([j.parent for j in clip.joints], q, t)
    np.testing.assert_allclose(pos[0], [[1, 2, 3], [1, -8, 3]], atol=1e-9)
    # Zrotation 90 degrees turns the -Y bone onto +X
    np.testing.assert_allclose(pos[1], [[0, 0, 0], [10, 0, 0]], atol=1e-9)


def test_channel_order_is_intrinsic_in_listed_order():
    text = TWO_JOINTS.replace("CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
                              "CHANNELS 6 Xposition Yposition Zposition Xrotation Yrotation Zrotation")
    text = text.replace("0 0 0 90 0 0 0 0 0", "0 0 0 90 90 0 0 0 0")  # X then Y
    clip = parse_bvh(text)
    q, t = local_transforms(clip)
    pos = forward_kinematics([j.parent for j in clip.joints], q, t)
    # R = Rx(90) @ Ry(90): Ry keeps -Y, then Rx turns -Y onto -Z
    np.testing.assert_allclose(pos[1, 1], [0, 0, -10], atol=1e-9)


def test_position_channels_on_a_child_replace_its_offset():
    text = TWO_JOINTS.replace("    CHANNELS 3 Zrotation Xrotation Yrotation",
                              "    CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation")
    text = text.replace("1 2 3 0 0 0 0 0 0", "1 2 3 0 0 0 0 -5 0 0 0 0").replace(
        "0 0 0 90 0 0 0 0 0", "0 0 0 0 0 0 0 -10 0 0 0 0")
    clip = parse_bvh(text)
    q, t = local_transforms(clip)
    pos = forward_kinematics([j.parent for j in clip.joints], q, t)
    np.testing.assert_allclose(pos[0, 1], [1, -3, 3], atol=1e-9)


@pytest.mark.parametrize("mutate, reason", [
    (lambda s: s[: s.index("0 0 0 90")], "truncated: header says 2 frames, file has 1 (ends at line 19)"),
    (lambda s: s.replace("0 0 0 90 0 0 0 0 0", "0 0 0 90 0 0 0 0"),
     "line 20: wrong channel count: expected 9 values per frame, got 8 (first bad frame 1)"),
    (lambda s: s.replace("0 0 0 90 0 0 0 0 0", "0 0 0 nan 0 0 0 0 0"),
     "line 20: NaN or infinite values in MOTION data (frame 1)"),
    (lambda s: s.replace("0 0 0 90 0 0 0 0 0", "0 0 0 ninety 0 0 0 0 0"),
     "line 20: non-numeric value in MOTION data"),
    (lambda s: s.replace("Frames: 2", "Frames: 0"), "line 17: zero-length clip (Frames: 0)"),
    (lambda s: s.replace("Frame Time: 0.5", "Frame Time: -1"), "line 18: bad frame time -1.0"),
    (lambda s: s.replace("MOTION", "MOTON"), "no MOTION section"),
    (lambda s: s.replace("  }\n}\nMOTION", "  }\nMOTION"),
     "unbalanced braces in HIERARCHY (1 still open at MOTION, line 15)"),
    (lambda s: s.replace("JOINT knee", "JOINTT knee"), "line 6: unexpected token 'JOINTT' in HIERARCHY"),
    (lambda s: s.replace("OFFSET 0 -10 0\n    CHANNELS", "OFFSET 0 -ten 0\n    CHANNELS"),
     "line 8: malformed HIERARCHY (could not convert string to float: '-ten')"),
    (lambda s: s.replace("CHANNELS 3 Zrotation", "CHANNELS 3 Wrotation"),
     "line 9: bad CHANNELS line for joint knee"),
    (lambda s: s.replace("HIERARCHY", "HIERARCHIE"), "does not start with HIERARCHY"),
])
def test_malformed_files_give_a_one_line_reason_with_the_line(mutate, reason):
    with pytest.raises(BVHError) as e:
        parse_bvh(mutate(TWO_JOINTS))
    assert str(e.value) == reason


def test_unknown_skeleton_names_the_closest_mapping_and_what_it_lacks(real_bvh_files):
    text = real_bvh_files[0].read_text().replace("UpperLeg_L", "LeftThigh").replace("Hand_R", "RightWrist")
    with pytest.raises(BVHError) as e:
        detect_map(parse_bvh(text))
    assert str(e.value) == (
        "unknown skeleton: the closest shipped mapping, bandai, finds no joint for l_hip, r_wrist; write a "
        "mapping with `mlct skeleton-template CLIP.bvh --out my_rig.json` and pass --skeleton my_rig.json"
    )
    with pytest.raises(BVHError, match="closest shipped mapping, bandai, finds no joint for any of the 22"):
        detect_map(parse_bvh(TWO_JOINTS))


def test_a_git_lfs_pointer_is_named(tmp_path):
    p = tmp_path / "clip.bvh"
    p.write_text("version https://git-lfs.github.com/spec/v1\noid sha256:abc\nsize 12\n")
    with pytest.raises(BVHError, match=r"^a Git LFS pointer, not BVH data: run `git lfs pull` in the"):
        read_bvh(p)


def test_a_mapping_file_loads_from_anywhere_and_by_shipped_name(tmp_path):
    doc = json.loads((SKELETON_DIR / "bandai.json").read_text()) | {"name": "my_rig"}
    (tmp_path / "rig.json").write_text(json.dumps(doc))
    mine = SkeletonMap.load(tmp_path / "rig.json")
    assert mine.joints == SkeletonMap.load("bandai").joints
    assert mine.describe() == f"my_rig ({tmp_path / 'rig.json'})"
    assert SkeletonMap.load("bandai").describe() == "bandai"


@pytest.mark.parametrize("change, message", [
    ({"unit_to_metres": "cm"}, "unit_to_metres must be a positive number (0.01 for centimetres)"),
    ({"up_axis": "x"}, 'up_axis must be "y" or "z", not \'x\''),
    ({"joints": ["Hips"]}, "joints must map each SMPL joint to a BVH joint name"),
    ({"joints": {"pelvis": {"lerp": ["a", "b", 2]}}},
     'joints.pelvis must be a BVH joint name or {"lerp": [joint a, joint b, weight 0-1]}'),
])
def test_bad_mapping_files_give_one_line(tmp_path, change, message):
    doc = json.loads((SKELETON_DIR / "bandai.json").read_text())
    if "joints" in change and isinstance(change["joints"], dict):
        doc["joints"] |= change["joints"]
    else:
        doc |= change
    p = tmp_path / "rig.json"
    p.write_text(json.dumps(doc))
    with pytest.raises(ValueError) as e:
        SkeletonMap.load(p)
    assert str(e.value) == f"{p}: {message}"


def test_resample_keeps_endpoints_and_slerps():
    clip = parse_bvh(TWO_JOINTS)
    q, t = local_transforms(clip)
    q2, t2 = resample(q, t, 2.0, 4.0)  # 2 fps -> 4 fps: one frame in between
    assert q2.shape[0] == 3
    pos = forward_kinematics([j.parent for j in clip.joints], q2, t2)
    mid = pos[1, 1] - pos[1, 0]
    np.testing.assert_allclose(np.linalg.norm(mid), 10, atol=1e-9)  # slerp keeps the bone rigid
    np.testing.assert_allclose(np.degrees(np.arctan2(mid[0], -mid[1])), 45, atol=1e-6)


def test_real_clips_import_to_22_joints_in_metres(real_bvh_files):
    for f in real_bvh_files:
        clip = read_bvh(f)
        j = bvh_to_joints(f)
        assert j.shape[1:] == (22, 3)
        expected = int(np.floor((clip.num_frames - 1) / clip.fps * 20 + 1e-9)) + 1
        assert j.shape[0] == expected
        height = j[:, SMPL22.index("head"), 1].max() - j[:, :, 1].min()
        assert 1.3 < height < 2.0  # metres, Y up


def test_bone_lengths_are_constant_within_1mm(real_bvh_files):
    for f in real_bvh_files:
        j = bvh_to_joints(f)
        for c, p in enumerate(SMPL22.parents):
            if p >= 0:
                lengths = np.linalg.norm(j[:, c] - j[:, p], axis=-1)
                assert lengths.max() - lengths.min() < 1e-3, (f.name, SMPL22.joint_names[c])


def test_left_is_plus_x_when_walking_forward(real_bvh_files):
    from mlct.data.features import canonicalize

    walk = next(f for f in real_bvh_files if "walk-turn-left" in f.name)
    j = canonicalize(bvh_to_joints(walk))
    assert j[0, SMPL22.index("l_hip"), 0] > j[0, SMPL22.index("r_hip"), 0]
    assert j[10, 0, 2] > j[0, 0, 2] + 0.2  # walks towards +Z
    assert j[-1, 0, 0] > 0.5  # and turns left, towards +X
