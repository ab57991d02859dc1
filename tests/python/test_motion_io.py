"""motion_io: positions -> BVH / GLB / .npy and back, checked by independent readers.

The BVH is read back with mlct.data.bvh (the corpus parser) and the GLB with pygltflib plus a
forward-kinematics pass written here, so a writer bug cannot hide behind a matching reader.
"""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pygltflib as gltf
import pytest
from scipy.spatial.transform import Rotation

from mlct.data.bvh import forward_kinematics as forward_kinematics_bvh
from mlct.data.bvh import local_transforms, parse_bvh, read_bvh_positions
from mlct.data.skeleton import FPS, SMPL22, SMPL22_TPOSE
from mlct.inference.cleanup import cleanup
from mlct.motion_io import (
    fit_skeleton,
    forward_kinematics,
    motion_json,
    read_npy,
    write_bvh,
    write_glb,
    write_npy,
)
from mlct.motion_io.bvh_writer import depth_first
from mlct.motion_io.rigid_fit import fit_rigid
from mlct.motion_io.skeleton_fit import bone_directions, rest_directions
from mlct.motion_io.vectors import export_vector, rotation_only_vector

NAMES, PARENTS = list(SMPL22.joint_names), list(SMPL22.parents)
MM = 1e-3
VECTOR = Path(__file__).parents[1] / "vectors" / "motion_export.json"


def rigid_motion(frames: int = 40, seed: int = 0, spread: float = 0.8) -> np.ndarray:
    """(T, 22, 3) positions of a rigid skeleton under random joint rotations: exactly representable."""
    rng = np.random.default_rng(seed)
    lengths = rng.uniform(0.05, 0.45, 22)
    offsets = np.asarray(SMPL22.raw_offsets) * lengths[:, None]
    rotations = (
        Rotation.from_rotvec(rng.normal(0, spread, (frames * 22, 3))).as_matrix().reshape(frames, 22, 3, 3)
    )
    root = np.cumsum(rng.normal(0, 0.02, (frames, 3)), axis=0) + [0.0, 0.9, 0.0]
    translations = np.broadcast_to(offsets, (frames, 22, 3)).copy()
    translations[:, 0] = root
    return forward_kinematics(PARENTS, translations, rotations).astype(np.float32)


def stretching_motion(frames: int = 40, seed: int = 0, stretch: float = 0.05) -> np.ndarray:
    """A rigid motion whose every bone changes length by up to `stretch` (metres) over time, as
    generated forearms do (~5 cm): no fixed-offset skeleton can represent it."""
    joints = rigid_motion(frames, seed).astype(np.float64)
    rng = np.random.default_rng(seed + 100)
    phase = rng.uniform(0, 2 * np.pi, 22)
    out = joints.copy()
    for j in range(1, 22):  # parents first: move each joint along its bone, carrying its subtree
        p = PARENTS[j]
        bone = joints[:, j] - joints[:, p]
        scale = 1 + stretch * np.sin(np.linspace(0, 3, frames) + phase[j])[:, None] / np.linalg.norm(
            bone, axis=-1, keepdims=True
        ).clip(0.05)
        out[:, j] = out[:, p] + bone * scale
    return out


def _bone_lengths(joints: np.ndarray) -> np.ndarray:
    return np.linalg.norm(joints[:, 1:] - joints[:, PARENTS[1:]], axis=-1)


def _in_smpl_order(positions: np.ndarray, names: list[str]) -> np.ndarray:
    return positions[:, [names.index(n) for n in NAMES]]


# ---------------------------------------------------------------------------- skeleton fit
def test_fit_reproduces_a_rigid_motion_exactly() -> None:
    joints = rigid_motion()
    fit = fit_skeleton(joints, NAMES, PARENTS)
    assert np.abs(fit.positions() - joints).max() < 1e-5
    np.testing.assert_allclose(np.linalg.det(fit.local_rotations), 1.0, atol=1e-9)  # proper rotations


def test_fit_reproduces_stretching_bones_exactly() -> None:
    joints = stretching_motion()
    assert np.ptp(_bone_lengths(joints), axis=0).max() > 0.04  # the bones really stretch
    fit = fit_skeleton(joints, NAMES, PARENTS)
    assert np.abs(fit.positions() - joints).max() < 1e-9


def test_fit_aims_single_child_bones_along_their_rest_direction() -> None:
    """A joint with one child turns its bone exactly onto the child: the child's translation in
    the parent's frame is the rest direction times the generated length; leaves never rotate."""
    joints = stretching_motion(frames=20)
    fit = fit_skeleton(joints, NAMES, PARENTS)
    for j in range(1, 22):
        siblings = [c for c in range(22) if PARENTS[c] == PARENTS[j]]
        if len(siblings) == 1:
            t = fit.translations[:, j]
            np.testing.assert_allclose(
                t / np.linalg.norm(t, axis=-1, keepdims=True),
                np.broadcast_to(SMPL22_TPOSE[j], t.shape),
                atol=1e-9,
            )
    leaves = [j for j in range(22) if j not in PARENTS]
    np.testing.assert_allclose(fit.local_rotations[:, leaves], np.broadcast_to(np.eye(3), (20, 5, 3, 3)))


def test_fit_bind_pose_is_the_median_translation_standing_on_the_floor() -> None:
    joints = rigid_motion(frames=31)
    joints[7, 4] += [0.0, -0.5, 0.0]  # one corrupted frame must not set the knee bone
    fit = fit_skeleton(joints, NAMES, PARENTS)
    np.testing.assert_allclose(fit.offsets[1:], np.median(fit.translations[:, 1:], axis=0))
    bind = fit.bind_positions()
    assert fit.offsets[0, 0] == fit.offsets[0, 2] == 0.0 and bind[:, 1].min() == pytest.approx(0.0, abs=1e-12)


def test_bone_directions_point_at_the_child_the_childrens_mean_or_along_the_leaf() -> None:
    bind = SMPL22.rest_pose(np.full(22, 0.2), SMPL22_TPOSE)
    directions = bone_directions(PARENTS, bind)
    np.testing.assert_allclose(directions[4], [0, -1, 0], atol=1e-12)  # l_knee -> l_ankle
    np.testing.assert_allclose(directions[20], [1, 0, 0], atol=1e-12)  # l_wrist continues the forearm
    np.testing.assert_allclose(directions[15], [0, 1, 0], atol=1e-12)  # head continues the neck
    kids = bind[[1, 2, 3]].mean(axis=0) - bind[0]
    np.testing.assert_allclose(directions[0], kids / np.linalg.norm(kids), atol=1e-12)


@pytest.mark.parametrize(
    ("joints", "names", "parents", "message"),
    [
        (np.zeros((5, 22)), NAMES, PARENTS, "shape"),
        (np.full((5, 22, 3), np.nan), NAMES, PARENTS, "NaN"),
        (np.zeros((5, 21, 3)), NAMES, PARENTS, "21 joints"),
        (np.zeros((5, 22, 3)), NAMES, [0, *PARENTS[1:]], "parents must start with -1"),
        (np.zeros((5, 22, 3)), ["a b"] + NAMES[1:], PARENTS, "whitespace"),
    ],
)
def test_bad_motion_is_refused_with_a_reason(
    joints: np.ndarray, names: list, parents: list, message: str
) -> None:
    with pytest.raises(ValueError, match=message):
        write_bvh(io.StringIO(), joints, FPS, names, parents)


def test_unknown_skeleton_needs_a_rest_pose() -> None:
    names = [f"j{k}" for k in range(22)]
    with pytest.raises(ValueError, match="pass rest_pose"):
        fit_skeleton(rigid_motion(), names, PARENTS)
    rest = SMPL22.rest_pose(np.full(22, 0.2))
    fit = fit_skeleton(stretching_motion(), names, PARENTS, rest_pose=rest)
    assert np.abs(fit.positions() - stretching_motion()).max() < 1e-9


# ---------------------------------------------------------------------------- BVH
@pytest.mark.parametrize("order", ["ZXY", "XYZ"])
def test_bvh_round_trip_within_a_millimetre(tmp_path: Path, order: str) -> None:
    joints = stretching_motion(frames=60)
    path = tmp_path / "motion.bvh"
    write_bvh(path, joints, FPS, NAMES, PARENTS, euler_order=order)
    positions, names, fps = read_bvh_positions(path)
    assert sorted(names) == sorted(NAMES) and fps == pytest.approx(FPS)
    assert np.abs(_in_smpl_order(positions, names) - joints).max() < 0.01 * MM


def test_bvh_header_is_the_bind_pose_hierarchy(tmp_path: Path) -> None:
    joints = stretching_motion(frames=10)
    buffer = io.StringIO()
    write_bvh(buffer, joints, FPS, NAMES, PARENTS)
    clip = parse_bvh(buffer.getvalue())
    assert clip.num_frames == 10 and clip.frame_time == pytest.approx(1 / FPS)
    six = ["Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"]
    assert all(j.channels == six for j in clip.joints)  # every joint: its generated bone length per frame
    assert clip.joints[0].name == "pelvis" and np.all(clip.joints[0].offset == 0.0)
    by_name = {j.name: j for j in clip.joints}
    fit = fit_skeleton(joints, NAMES, PARENTS)
    for j, name in enumerate(NAMES[1:], start=1):
        assert clip.joints[by_name[name].parent].name == NAMES[PARENTS[j]]
        np.testing.assert_allclose(by_name[name].offset, fit.offsets[j], atol=1e-6)
    # rotation channels at zero and positions at the OFFSETs give the T-pose: arms out along +-X
    # (left = +X), legs down, head up
    names = [j.name for j in clip.joints]
    for joint in clip.joints[1:]:
        clip.motion[:, joint.channel_start : joint.channel_start + 3] = joint.offset
    clip.motion[:, 3:6] = 0.0
    for joint in clip.joints:
        clip.motion[:, joint.channel_start + 3 : joint.channel_start + 6] = 0.0
    quats, trans = local_transforms(clip)
    rest = _in_smpl_order(forward_kinematics_bvh([j.parent for j in clip.joints], quats, trans), names)[0]
    at = dict(zip(NAMES, rest, strict=True))
    assert (
        at["l_wrist"][0] > at["l_elbow"][0] > at["l_shoulder"][0] > 0 > at["r_shoulder"][0] > at["r_wrist"][0]
    )
    assert at["l_ankle"][1] < at["l_knee"][1] < at["l_hip"][1] < at["neck"][1] < at["head"][1]
    text = buffer.getvalue()
    assert text.count("End Site") == 5  # wrists, feet, head
    assert "-0.000000" not in text
    wrist_end = text.split("JOINT l_wrist")[1].split("End Site")[1].split("OFFSET")[1].split("\n")[0]
    end = np.array(wrist_end.split(), dtype=float)  # continues the forearm by half its length
    np.testing.assert_allclose(end, fit.offsets[20] / 2, atol=1e-6)


def test_bvh_rotations_alone_keep_the_motion_close(tmp_path: Path) -> None:
    """A reader that ignores position channels below the root still gets the bones' directions."""
    joints = stretching_motion(frames=30, stretch=0.01)
    buffer = io.StringIO()
    write_bvh(buffer, joints, FPS, NAMES, PARENTS)
    clip = parse_bvh(buffer.getvalue())
    for joint in clip.joints[1:]:
        clip.motion[:, joint.channel_start : joint.channel_start + 3] = joint.offset
    quats, trans = local_transforms(clip)
    positions = forward_kinematics_bvh([j.parent for j in clip.joints], quats, trans)
    error = np.abs(_in_smpl_order(positions, [j.name for j in clip.joints]) - joints).max()
    assert MM < error < 0.1  # the stretch, summed along each chain


BRANCHES = {"pelvis_to_l_hip": "l_hip", "pelvis_to_r_hip": "r_hip", "spine3_to_l_collar": "l_collar",
            "spine3_to_r_collar": "r_collar"}


def _read_back(text: str) -> tuple[np.ndarray, list[str]]:
    """Every joint's world position as mlct.data.bvh reads the file (T, J, 3), and the names."""
    clip = parse_bvh(text)
    quats, trans = local_transforms(clip)
    names = [j.name for j in clip.joints]
    return forward_kinematics_bvh([j.parent for j in clip.joints], quats, trans), names


@pytest.mark.parametrize("order", ["ZXY", "XYZ"])
def test_rotation_only_bvh_of_a_cleaned_motion_is_exact(order: str) -> None:
    """Cleaned, the stretching bones keep one length: fixed OFFSETs and rotations alone put every
    joint back within the file's micrometre precision, the pelvis and spine3 children included."""
    joints = cleanup(stretching_motion(frames=60))
    buffer = io.StringIO()
    write_bvh(buffer, joints, FPS, NAMES, PARENTS, euler_order=order, rotation_only=True)
    positions, names = _read_back(buffer.getvalue())
    assert np.linalg.norm(_in_smpl_order(positions, names) - joints, axis=-1).max() < 0.01 * MM
    branch_at = {b: names.index(b) for b in BRANCHES}  # a branch joint sits on its parent joint
    for branch, child in BRANCHES.items():
        parent = NAMES[PARENTS[NAMES.index(child)]]
        at_parent = positions[:, names.index(parent)]
        np.testing.assert_allclose(positions[:, branch_at[branch]], at_parent, atol=1e-12)


def test_rotation_only_hierarchy_keeps_the_22_names_and_adds_branch_joints() -> None:
    joints = cleanup(rigid_motion(frames=10).astype(np.float64))
    buffer = io.StringIO()
    write_bvh(buffer, joints, FPS, NAMES, PARENTS, rotation_only=True)
    clip = parse_bvh(buffer.getvalue())
    assert [j.name for j in clip.joints if j.name not in BRANCHES] == [NAMES[k] for k in depth_first(PARENTS)]
    rotations = ["Zrotation", "Xrotation", "Yrotation"]
    assert clip.joints[0].channels == ["Xposition", "Yposition", "Zposition", *rotations]
    assert all(j.channels == rotations for j in clip.joints[1:])
    by_name = {j.name: j for j in clip.joints}
    parent_of = {j.name: clip.joints[j.parent].name for j in clip.joints[1:]}
    lengths = np.median(_bone_lengths(joints), axis=0)
    directions = rest_directions(NAMES, PARENTS, None)
    for j, name in enumerate(NAMES[1:], start=1):
        branch = f"{NAMES[PARENTS[j]]}_to_{name}"
        assert parent_of[name] == (branch if branch in BRANCHES else NAMES[PARENTS[j]])
        np.testing.assert_allclose(by_name[name].offset, directions[j] * lengths[j - 1], atol=1e-6)
    for branch, child in BRANCHES.items():
        assert parent_of[branch] == NAMES[PARENTS[NAMES.index(child)]] and np.all(by_name[branch].offset == 0)
    # spine1 and neck stay direct children: they continue their parents' bones
    assert parent_of["spine1"] == "pelvis" and parent_of["neck"] == "spine3"
    assert buffer.getvalue().count("End Site") == 5


def test_rotation_only_refuses_bones_that_change_length() -> None:
    with pytest.raises(ValueError) as e:
        write_bvh(io.StringIO(), stretching_motion(), FPS, NAMES, PARENTS, rotation_only=True)
    assert str(e.value).startswith("bone pelvis->l_hip changes length by ")
    assert str(e.value).endswith(
        "mm: a rotation-only BVH needs fixed bone lengths (a cleaned motion); write this one with "
        "per-joint positions"
    )


def test_rotation_only_fit_aims_the_main_child_exactly() -> None:
    """pelvis aims spine1 and spine3 aims neck with their own rotation, so a reader that drops the
    branch joints' rotations still has the spine and head where they are."""
    joints = cleanup(rigid_motion(frames=20).astype(np.float64))
    fit = fit_rigid(joints, NAMES, PARENTS)
    assert {NAMES[j]: NAMES[c] for j, c in enumerate(fit.main_child) if c >= 0} == {
        "pelvis": "spine1", "spine3": "neck"}
    assert sorted(NAMES[c] for c in fit.branch_rotations) == sorted(BRANCHES.values())
    assert np.abs(fit.positions() - joints).max() < 1e-9


def test_bvh_rejects_bad_fps_and_order() -> None:
    with pytest.raises(ValueError, match="fps must be a positive number"):
        write_bvh(io.StringIO(), rigid_motion(), 0, NAMES, PARENTS)
    with pytest.raises(ValueError, match="permutation of XYZ"):
        write_bvh(io.StringIO(), rigid_motion(), FPS, NAMES, PARENTS, euler_order="ZZY")


# ---------------------------------------------------------------------------- GLB
def _accessor(doc: gltf.GLTF2, index: int) -> np.ndarray:
    acc = doc.accessors[index]
    view = doc.bufferViews[acc.bufferView]
    dtype = {gltf.FLOAT: np.float32, gltf.UNSIGNED_SHORT: np.uint16}[acc.componentType]
    width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4, "MAT4": 16}[acc.type]
    assert view.byteOffset % 4 == 0  # GLB alignment
    flat = np.frombuffer(doc.binary_blob(), dtype, acc.count * width, view.byteOffset + (acc.byteOffset or 0))
    return flat.reshape(acc.count, width)


def _node_parents(doc: gltf.GLTF2, num_joints: int) -> list[int]:
    parent = [-1] * num_joints
    for j in range(num_joints):
        for c in doc.nodes[j].children:
            parent[c] = j
    return parent


def _glb_world(doc: gltf.GLTF2, frames: int, num_joints: int) -> tuple[np.ndarray, np.ndarray]:
    """Sample the animation at each frame time and run forward kinematics over the node tree:
    (T, J, 3) world positions and (T, J, 3, 3) world rotations. frames=0: the rest pose alone."""
    count = max(frames, 1)
    rotation = np.array([doc.nodes[j].rotation or [0, 0, 0, 1] for j in range(num_joints)])[None].repeat(
        count, 0
    )
    translation = np.array([doc.nodes[j].translation or [0, 0, 0] for j in range(num_joints)])[None].repeat(
        count, 0
    )
    if frames:
        animation = doc.animations[0]
        for channel in animation.channels:
            out = _accessor(doc, animation.samplers[channel.sampler].output)
            target = rotation if channel.target.path == "rotation" else translation
            target[:, channel.target.node] = out
    parent = _node_parents(doc, num_joints)
    local = Rotation.from_quat(rotation.reshape(-1, 4)).as_matrix().reshape(count, num_joints, 3, 3)
    world, pos = np.empty_like(local), np.empty((count, num_joints, 3))
    for j in range(num_joints):
        p = parent[j]
        world[:, j] = local[:, j] if p < 0 else world[:, p] @ local[:, j]
        pos[:, j] = (
            translation[:, j]
            if p < 0
            else pos[:, p] + np.einsum("tab,tb->ta", world[:, p], translation[:, j])
        )
    return pos, world


def test_glb_animation_reproduces_the_joints(tmp_path: Path) -> None:
    joints = stretching_motion(frames=45)
    path = tmp_path / "motion.glb"
    write_glb(path, joints, FPS, NAMES, PARENTS)
    assert path.read_bytes()[:4] == b"glTF"
    doc = gltf.GLTF2.load_binary(str(path))
    assert [n.name for n in doc.nodes[:22]] == NAMES
    channels = doc.animations[0].channels
    assert sorted((c.target.node, c.target.path) for c in channels) == sorted(
        (j, path) for j in range(22) for path in ("rotation", "translation")
    )
    times = _accessor(doc, doc.animations[0].samplers[0].input).ravel()
    np.testing.assert_allclose(times, np.arange(45) / FPS, atol=1e-6)
    assert np.abs(_glb_world(doc, 45, 22)[0] - joints).max() < 0.01 * MM


def test_glb_rest_pose_turns_each_node_along_its_bone(tmp_path: Path) -> None:
    """Blender's glTF importer draws a bone along its node's +Y: in the rest pose that axis must
    point at the child (the children's mean for pelvis and spine3, the incoming bone for leaves)."""
    joints = stretching_motion(frames=20)
    path = tmp_path / "motion.glb"
    write_glb(path, joints, FPS, NAMES, PARENTS)
    doc = gltf.GLTF2.load_binary(str(path))
    rest, world = _glb_world(doc, 0, 22)
    np.testing.assert_allclose(rest[0], fit_skeleton(joints, NAMES, PARENTS).bind_positions(), atol=1e-6)
    want = bone_directions(PARENTS, rest[0])
    got = world[0, :, :, 1]  # each node's +Y in world coordinates
    assert np.sum(want * got, axis=-1).min() > 1 - 1e-9
    np.testing.assert_allclose(np.linalg.det(world[0]), 1.0, atol=1e-9)
    assert np.abs(world[0, :, :, 1] - [0, 1, 0]).max() > 0.5  # not every bone straight up


def test_glb_is_a_consistent_skinned_mesh(tmp_path: Path) -> None:
    joints = stretching_motion(frames=20)
    path = tmp_path / "motion.glb"
    write_glb(path, joints, FPS, NAMES, PARENTS)
    doc = gltf.GLTF2.load_binary(str(path))
    skin, primitive = doc.skins[0], doc.meshes[0].primitives[0]
    mesh_node = next(n for n in doc.nodes if n.mesh is not None)
    assert mesh_node.skin == 0 and skin.joints == list(range(22))
    assert doc.scenes[doc.scene].nodes == [0, doc.nodes.index(mesh_node)]
    # inverse bind matrices invert the nodes' rest world matrices
    inverse_bind = _accessor(doc, skin.inverseBindMatrices).reshape(22, 4, 4).transpose(0, 2, 1)
    rest, world = _glb_world(doc, 0, 22)
    rest_world = np.tile(np.eye(4), (22, 1, 1))
    rest_world[:, :3, :3], rest_world[:, :3, 3] = world[0], rest[0]
    np.testing.assert_allclose(inverse_bind @ rest_world, np.broadcast_to(np.eye(4), (22, 4, 4)), atol=1e-5)
    assert np.all(inverse_bind[:, 3] == [0, 0, 0, 1])
    positions = _accessor(doc, primitive.attributes.POSITION)
    accessor = doc.accessors[primitive.attributes.POSITION]
    np.testing.assert_allclose(accessor.min, positions.min(0))
    np.testing.assert_allclose(accessor.max, positions.max(0))
    weights = _accessor(doc, primitive.attributes.WEIGHTS_0)
    np.testing.assert_allclose(weights.sum(1), 1.0)
    assert _accessor(doc, primitive.attributes.JOINTS_0).max() < 22
    # every triangle faces the way its normal points (counter-clockwise outside, glTF 3.7.2.1)
    tri = _accessor(doc, primitive.indices).reshape(-1, 3)
    normals = _accessor(doc, primitive.attributes.NORMAL)
    corners = positions[tri]
    faces = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    assert np.all(np.sum(faces * normals[tri[:, 0]], axis=1) > 0)
    # rotations are unit quaternions without sign flips between frames (slerp takes the short way)
    for channel in doc.animations[0].channels:
        if channel.target.path != "rotation":
            continue
        quats = _accessor(doc, doc.animations[0].samplers[channel.sampler].output)
        np.testing.assert_allclose(np.linalg.norm(quats, axis=1), 1.0, atol=1e-6)
        assert np.all(np.sum(quats[1:] * quats[:-1], axis=1) >= 0)


# ---------------------------------------------------------------------------- npy / json
def test_npy_round_trip_and_shape_check(tmp_path: Path) -> None:
    joints = rigid_motion(frames=33)
    write_npy(tmp_path / "m.npy", joints.astype(np.float64))
    back = np.load(tmp_path / "m.npy")
    assert back.shape == (33, 22, 3) and back.dtype == np.float32
    np.testing.assert_array_equal(read_npy(tmp_path / "m.npy"), joints)
    np.save(tmp_path / "bad.npy", np.zeros((4, 21, 3)))
    with pytest.raises(ValueError, match=r"bad\.npy: expected shape \(frames, 22, 3\)"):
        read_npy(tmp_path / "bad.npy")
    with pytest.raises(ValueError, match="shape"):
        write_npy(tmp_path / "x.npy", np.zeros((4, 22)))


def test_motion_json_is_flat_row_major() -> None:
    joints = rigid_motion(frames=3)
    data = json.loads(motion_json(joints, FPS, NAMES, PARENTS))
    assert data["frames"] == 3 and data["joint_names"] == NAMES and data["parents"] == PARENTS
    np.testing.assert_allclose(np.reshape(data["joints"], (3, 22, 3)), joints, atol=1e-6)


def test_files_of_real_model_output_reproduce_the_joints(tmp_path: Path) -> None:
    """Generated bones stretch from frame to frame; both files still put every joint within 1 mm."""
    from test_onnx_pipeline import _real_pipeline

    real = _real_pipeline()
    result = real.generate(
        real.examples[0], nfe=2, omega=float(real.controls["omega"]["default"]), seconds=4.0, seed=0
    )
    skeleton = (real.fps, real.joint_names, real.parents, real.rest_pose)
    write_bvh(tmp_path / "real.bvh", result.joints, *skeleton)
    write_glb(tmp_path / "real.glb", result.joints, *skeleton)
    positions, names, _ = read_bvh_positions(tmp_path / "real.bvh")
    assert np.abs(_in_smpl_order(positions, names) - result.joints).max() < MM
    doc = gltf.GLTF2.load_binary(str(tmp_path / "real.glb"))
    assert np.abs(_glb_world(doc, len(result.joints), 22)[0] - result.joints).max() < MM


def test_the_export_vector_matches_the_writers() -> None:
    """tests/vectors/motion_export.json (which the browser's exporters replay) is what the Python
    writers produce today: regenerate it with `python -m mlct_export.make_vectors` after changing them."""
    vector = json.loads(VECTOR.read_text())
    frames = vector["frames"]
    joints = np.reshape(vector["joints"], (frames, 22, 3))
    rest = np.reshape(vector["rest_pose"], (22, 3))
    fresh = export_vector(joints, vector["fps"], vector["joint_names"], vector["parents"], rest)
    for fmt in ("bvh", "gltf"):
        assert vector[fmt].keys() == fresh[fmt].keys()
        for key, value in fresh[fmt].items():
            if isinstance(value, str) or (isinstance(value, list) and isinstance(value[0], str)):
                assert vector[fmt][key] == value
            elif isinstance(value, dict):
                assert vector[fmt][key].keys() == value.keys()
                for name, v in value.items():
                    np.testing.assert_allclose(vector[fmt][key][name], v, atol=1e-6, err_msg=f"{fmt}.{key}")
            else:
                np.testing.assert_allclose(vector[fmt][key], value, atol=1e-6, err_msg=f"{fmt}.{key}")
    # and the files written from those joints hold those numbers
    buffer = io.StringIO()
    write_bvh(buffer, joints, vector["fps"], vector["joint_names"], vector["parents"], rest)
    clip = parse_bvh(buffer.getvalue())
    np.testing.assert_allclose(clip.motion.ravel(), vector["bvh"]["motion"], atol=1e-6)
    # the cleaned motion's rotation-only file, byte for byte
    cleaned = vector["rotation_only"]
    shaped = np.reshape(cleaned["joints"], (cleaned["frames"], 22, 3))
    args = (vector["fps"], vector["joint_names"], vector["parents"], rest)
    assert rotation_only_vector(shaped, *args)["text"] == cleaned["text"]
    buffer = io.StringIO()
    write_bvh(buffer, shaped, *args[:3], rest_pose=rest, rotation_only=True)
    assert buffer.getvalue() == cleaned["text"]
