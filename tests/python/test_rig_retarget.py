"""Motions on character rigs: the presets, rotation-only retargeting, and the BVH and GLB of it.

For each preset a rig is built from it with the motion's proportions (mlct.motion_io.rig_proportions); real
generated motions after the clean-up (tests/vectors/cleanup.json) are retargeted, written and read
back, and the rig's mapped bones must follow our joints, times the leg-length ratio, within 2 cm
at every frame, with nothing but the root translated and the preset's names and hierarchy.
"""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import numpy as np
import pygltflib as gltf
import pytest
from test_motion_io import _accessor, _glb_world

from mlct.cli import main
from mlct.data.bvh import read_bvh, read_bvh_positions
from mlct.data.skeleton import SMPL22
from mlct.motion_io.retarget import retarget
from mlct.motion_io.rig import PRESET_DIR, RigError, load_rig, preset_names, rig_dict, rig_from_dict
from mlct.motion_io.rig_files import write_rig_bvh, write_rig_glb
from mlct.motion_io.rig_proportions import with_proportions

VECTORS = Path(__file__).resolve().parents[1] / "vectors" / "cleanup.json"
CASES = {c["name"]: c for c in json.loads(VECTORS.read_text())["cases"]}
FPS = 20.0
TOLERANCE_M = 0.02
PRESETS = ("mixamo", "ue5", "vrm", "unity")


def cleaned(name: str) -> np.ndarray:
    case = CASES[name]
    return np.array(case["cleaned"], dtype=np.float64).reshape(case["frames"], SMPL22.num_joints, 3)


def mapped(rig, positions: np.ndarray) -> np.ndarray:
    """(T, 22, 3): the rig bones our joints drive, in our joint order."""
    return positions[:, [rig.joints[n] for n in SMPL22.joint_names]]


def test_the_presets_are_the_four_rigs_with_their_published_names() -> None:
    assert set(PRESETS) <= set(preset_names())
    expect = {  # (unit, up, bones that must be there)
        "mixamo": (0.01, "y", {"mixamorig:Hips", "mixamorig:LeftUpLeg", "mixamorig:LeftHandIndex1"}),
        "ue5": (0.01, "z", {"pelvis", "spine_05", "thigh_l", "ball_l", "clavicle_l", "upperarm_twist_01_l"}),
        "vrm": (1.0, "y", {"hips", "upperChest", "leftUpperLeg", "leftThumbMetacarpal", "leftToes"}),
        "unity": (1.0, "y", {"Hips", "UpperChest", "LeftUpperLeg", "LeftToes", "LeftThumbProximal"}),
    }
    for name, (unit, up, bones) in expect.items():
        rig = load_rig(name)
        assert (rig.unit_to_metres, rig.up_axis) == (unit, up)
        assert bones <= set(rig.bones)
        assert rig.parents[0] == -1 and all(0 <= p < b for b, p in enumerate(rig.parents) if b)
        rest = rig.rest_metres()  # a standing adult in our frame: head up, left at +X, toes forward
        head, pelvis = rest[rig.joints["head"]], rest[rig.joints["pelvis"]]
        assert 0.85 < pelvis[1] < 1.1 and head[1] - pelvis[1] > 0.5
        assert rest[rig.joints["l_wrist"]][0] > 0.4 and rest[rig.joints["r_wrist"]][0] < -0.4
        assert rest[rig.joints["l_foot"]][2] > rest[rig.joints["l_ankle"]][2]
    # UE5's mannequin is in an A-pose: the hands well below the shoulders
    ue5 = load_rig("ue5").rest_metres()
    assert ue5[load_rig("ue5").joints["l_wrist"]][1] < ue5[load_rig("ue5").joints["l_shoulder"]][1] - 0.3


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("case", ["walk", "run", "wave"])
def test_the_bvh_on_a_rig_follows_the_joints_within_2_cm(tmp_path: Path, preset: str, case: str) -> None:
    joints = cleaned(case)
    rig = with_proportions(load_rig(preset), joints)
    motion = retarget(joints, rig)
    path = tmp_path / f"{preset}.bvh"
    write_rig_bvh(path, motion, FPS)
    clip = read_bvh(path)
    assert sorted(j.name for j in clip.joints) == sorted(rig.bones)
    file_parents = {j.name: clip.joints[j.parent].name if j.parent >= 0 else None for j in clip.joints}
    assert file_parents == {
        b: rig.bones[p] if p >= 0 else None for b, p in zip(rig.bones, rig.parents, strict=True)
    }
    assert [len(j.channels) for j in clip.joints] == [6] + [3] * (len(rig.bones) - 1)
    for joint in clip.joints[1:]:
        b = rig.bones.index(joint.name)
        np.testing.assert_allclose(joint.offset, rig.rest[b] - rig.rest[rig.parents[b]], atol=1e-5)
    driven = {rig.bones[b] for b in rig.joints.values()}
    for joint in clip.joints[1:]:  # bones no joint drives keep their rest rotation
        if joint.name not in driven:
            assert not np.any(clip.motion[:, joint.channel_start : joint.channel_start + 3]), joint.name
    positions, names, fps = read_bvh_positions(path)
    assert fps == pytest.approx(FPS)
    ours = positions[:, [names.index(b) for b in rig.bones]] @ rig.axes.T * rig.unit_to_metres
    error = np.linalg.norm(mapped(rig, ours) - motion.scale * joints, axis=-1)
    worst = dict(zip(SMPL22.joint_names, error.max(axis=0).round(4), strict=True))
    assert error.max() < TOLERANCE_M, f"{preset} {case}: per-joint max error (m) {worst}"


@pytest.mark.parametrize("preset", PRESETS)
def test_the_glb_on_a_rig_has_its_skin_rest_pose_and_follows_the_joints(tmp_path: Path, preset: str) -> None:
    joints = cleaned("walk")
    rig = with_proportions(load_rig(preset), joints)
    motion = retarget(joints, rig)
    path = tmp_path / f"{preset}.glb"
    write_rig_glb(path, motion, FPS)
    doc = gltf.GLTF2.load_binary(str(path))
    bones = len(rig.bones)
    assert [n.name for n in doc.nodes[:bones]] == list(rig.bones)
    assert doc.skins[0].joints == list(range(bones))
    channels = {(c.target.node, c.target.path) for c in doc.animations[0].channels}
    assert channels == {(b, "rotation") for b in range(bones)} | {(0, "translation")}
    rest, _ = _glb_world(doc, 0, bones)
    np.testing.assert_allclose(rest[0], rig.rest_metres(), atol=1e-6)
    stored = _accessor(doc, doc.skins[0].inverseBindMatrices).reshape(bones, 4, 4)
    bind = np.linalg.inv(stored.transpose(0, 2, 1).astype(np.float64))  # glTF matrices are column-major
    np.testing.assert_allclose(bind[:, :3, 3], rig.rest_metres(), atol=1e-5)
    posed, _ = _glb_world(doc, len(joints), bones)
    error = np.linalg.norm(mapped(rig, posed) - motion.scale * joints, axis=-1)
    assert error.max() < TOLERANCE_M


@pytest.mark.parametrize("preset", PRESETS)
def test_on_the_presets_own_proportions_every_driven_bone_points_along_ours(preset: str) -> None:
    """With the preset's own rest pose the rig keeps its lengths: the pelvis lands on ours, scaled,
    and every bone with one child turns to our bone's direction."""
    joints = cleaned("kick")
    rig = load_rig(preset)
    motion = retarget(joints, rig)
    rigged = mapped(rig, motion.positions_metres())
    np.testing.assert_allclose(rigged[:, 0], motion.scale * joints[:, 0], atol=1e-9)
    for j, p in enumerate(SMPL22.parents):
        if p < 0 or sum(q == p for q in SMPL22.parents) > 1:
            continue  # the pelvis's and spine3's other children sit at the rig's rest offsets
        theirs = rigged[:, j] - rigged[:, p]
        ours = joints[:, j] - joints[:, p]
        cosine = np.sum(theirs * ours, -1) / np.linalg.norm(theirs, axis=-1) / np.linalg.norm(ours, axis=-1)
        assert cosine.min() > np.cos(np.radians(0.01)), SMPL22.joint_names[j]
    assert motion.scale == pytest.approx(rig.leg_length_m() / 0.80, rel=0.1)  # our legs: ~0.8 m


def test_the_root_alone_moves_and_the_motion_moves_it(tmp_path: Path) -> None:
    joints = cleaned("walk")
    motion = retarget(joints, load_rig("mixamo"))
    travelled = np.linalg.norm(motion.root_positions[-1] - motion.root_positions[0]) * 0.01
    ours = np.linalg.norm(joints[-1, 0] - joints[0, 0])
    assert travelled == pytest.approx(motion.scale * ours, rel=1e-9) and ours > 0.5


def test_an_unknown_rig_lists_the_presets() -> None:
    with pytest.raises(RigError, match=r"unknown rig 'mixamoo': the presets are .*mixamo.*ue5.*unity.*vrm"):
        load_rig("mixamoo")


def _preset(name: str) -> dict:
    return json.loads((PRESET_DIR / f"{name}.json").read_text())


def test_a_preset_that_maps_a_bone_it_lacks_says_which() -> None:
    doc = _preset("ue5")
    doc["bones"] = [b for b in doc["bones"] if b["name"] != "calf_l"]
    doc["bones"] = [b if b["parent"] != "calf_l" else {**b, "parent": "thigh_l"} for b in doc["bones"]]
    with pytest.raises(RigError, match=r"^x.json: joints name bone\(s\) the rig lacks: l_knee -> 'calf_l'$"):
        rig_from_dict(doc, "x.json")


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d["joints"].pop("head"), r"joints: no bone for head$"),
        (lambda d: d.pop("bones"), r"missing key\(s\) bones$"),
        (lambda d: d.update(up_axis="x"), r"up_axis must be \"y\" or \"z\", not 'x'$"),
        (lambda d: d.update(unit_to_metres=0), r"unit_to_metres must be a positive number"),
        (lambda d: d["bones"][3].update(rest=[1, 2]), r"rest must be 3 numbers"),
        (
            lambda d: d["bones"][3].update(parent="nowhere"),
            r"its parent 'nowhere' must be a bone listed before",
        ),
        (
            lambda d: d["joints"].update(l_knee="mixamorig:LeftHandIndex1"),
            r"joints.l_knee = 'mixamorig:LeftHandIndex1' hangs from l_wrist's bone, "
            r"but must hang from l_hip's$",
        ),
        (lambda d: d["joints"].update(l_knee="mixamorig:Spine"), r"spine1 and l_knee drive one bone"),
    ],
)
def test_a_malformed_rig_file_gets_one_line(change, message: str) -> None:
    doc = _preset("mixamo")
    change(doc)
    with pytest.raises(RigError, match=message) as caught:
        rig_from_dict(doc, "my_rig.json")
    assert "\n" not in str(caught.value)


def test_a_rig_file_that_is_not_json_is_named(tmp_path: Path) -> None:
    path = tmp_path / "broken.json"
    path.write_text('{"name": "x",\n  "bones": [')
    with pytest.raises(RigError, match=r"broken.json: not valid JSON \(line 2"):
        load_rig(path)


def test_mlct_generate_writes_on_the_rig_and_refuses_an_unknown_one(tmp_path: Path) -> None:
    out, err = io.StringIO(), io.StringIO()
    bvh, glb = tmp_path / "walk.bvh", tmp_path / "walk.glb"
    argv = ["generate", "a person walks forward", "--seconds", "1", "--rig", "vrm", "--out", str(bvh)]
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        assert main([*argv, "--out", str(glb)]) == 0
    assert [j.name for j in read_bvh(bvh).joints] == list(load_rig("vrm").bones)
    assert gltf.GLTF2.load_binary(str(glb)).nodes[0].name == "hips"
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        assert main(["generate", "a walk", "--rig", "robot", "--out", str(tmp_path / "x.bvh")]) != 0
    assert "unknown rig 'robot': the presets are mixamo, ue5, unity, vrm" in err.getvalue()
    assert not (tmp_path / "x.bvh").exists()


def test_fbx_without_blender_says_how_to_get_it_before_generating(tmp_path: Path, monkeypatch) -> None:
    from mlct.apps import fbx

    glb = tmp_path / "walk.glb"
    write_rig_glb(glb, retarget(cleaned("walk"), load_rig("unity")), FPS)
    monkeypatch.delenv("MLCT_BLENDER_PYTHON", raising=False)
    monkeypatch.setattr(fbx, "REPO", tmp_path)  # a checkout without .venv-blender
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        assert main(["generate", "a walk", "--rig", "unity", "--out", str(tmp_path / "walk.fbx")]) != 0
    assert err.getvalue().splitlines()[0].endswith(
        "FBX needs Blender's bpy and none was found: make it with `python3.11 -m venv .venv-blender && "
        ".venv-blender/bin/pip install bpy==5.0.1` (or set MLCT_BLENDER_PYTHON to a Python that has it)"
    )
    assert not (tmp_path / "walk.fbx").exists()
    assert fbx.motion_fps(glb) == FPS


def test_a_rig_saved_with_its_own_rest_pose_reads_back_and_drives_the_files(tmp_path: Path) -> None:
    rig = with_proportions(load_rig("ue5"), cleaned("walk"))
    path = tmp_path / "my_mannequin.json"
    path.write_text(json.dumps(rig_dict(rig)))
    again = load_rig(path)
    assert (again.bones, again.parents, again.joints, again.up_axis) == (
        rig.bones,
        rig.parents,
        rig.joints,
        "z",
    )
    np.testing.assert_allclose(again.rest, rig.rest)
    bvh = tmp_path / "walk.bvh"
    argv = ["generate", "a person walks forward", "--seconds", "1", "--no-cleanup", "--rig", str(path)]
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        assert main([*argv, "--out", str(bvh)]) == 0
    clip = read_bvh(bvh)  # a raw motion too: the rig keeps its lengths, only the root moves
    assert clip.joints[0].name == "root" and all(len(j.channels) == 3 for j in clip.joints[1:])
    hips = clip.joints[[j.name for j in clip.joints].index("thigh_l")]
    np.testing.assert_allclose(
        hips.offset, rig.rest[rig.joints["l_hip"]] - rig.rest[rig.joints["pelvis"]], atol=1e-5
    )


def test_the_rig_vector_is_what_the_retargeting_writes() -> None:
    """tests/vectors/rig_retarget.json (python -m mlct_export.make_vectors) holds the cleaned walk
    on every preset, for a TypeScript twin of the retargeting to replay; it must stay current."""
    from mlct.motion_io.vectors import rig_vector

    vector = json.loads((VECTORS.parent / "rig_retarget.json").read_text())
    joints = np.array(vector["joints"]).reshape(vector["frames"], SMPL22.num_joints, 3)
    np.testing.assert_allclose(joints, cleaned("walk")[: vector["frames"]], atol=1e-6)
    fresh = rig_vector(joints, vector["fps"], [c["preset"] for c in vector["cases"]])
    assert [c["preset"] for c in vector["cases"]] == preset_names()
    for stored, now in zip(vector["cases"], fresh["cases"], strict=True):
        assert stored["rig"] == now["rig"] and stored["bvh"] == now["bvh"]
        for key in ("scale", "root_positions", "local_rotations"):
            np.testing.assert_allclose(stored[key], now[key], atol=1e-7)
