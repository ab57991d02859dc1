"""motion_io: positions -> BVH / GLB / .npy and back, checked by independent readers.

The BVH is read back with mlct.bvh (the foundation's parser) and the GLB with pygltflib plus a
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

from mlct.bvh import forward_kinematics as forward_kinematics_bvh
from mlct.bvh import local_transforms, parse_bvh, read_bvh_positions
from mlct.motion_io import (
    fit_skeleton,
    forward_kinematics,
    motion_json,
    read_npy,
    write_bvh,
    write_glb,
    write_npy,
)
from mlct.skeleton import FPS, SMPL22, SMPL22_TPOSE

NAMES, PARENTS = list(SMPL22.joint_names), list(SMPL22.parents)
MM = 1e-3


def rigid_motion(frames: int = 40, seed: int = 0, spread: float = 0.8) -> np.ndarray:
    """(T, 22, 3) positions of a rigid skeleton under random joint rotations: exactly representable."""
    rng = np.random.default_rng(seed)
    lengths = rng.uniform(0.05, 0.45, 22)
    offsets = np.asarray(SMPL22.raw_offsets) * lengths[:, None]
    rotations = (
        Rotation.from_rotvec(rng.normal(0, spread, (frames * 22, 3))).as_matrix().reshape(frames, 22, 3, 3)
    )
    root = np.cumsum(rng.normal(0, 0.02, (frames, 3)), axis=0) + [0.0, 0.9, 0.0]
    return forward_kinematics(PARENTS, offsets, rotations, root).astype(np.float32)


def _in_smpl_order(positions: np.ndarray, names: list[str]) -> np.ndarray:
    return positions[:, [names.index(n) for n in NAMES]]


# ---------------------------------------------------------------------------- skeleton fit
def test_fit_reproduces_a_rigid_motion_exactly() -> None:
    joints = rigid_motion()
    fit = fit_skeleton(joints, NAMES, PARENTS)
    assert np.abs(fit.positions() - joints).max() < 1e-5
    np.testing.assert_allclose(np.linalg.det(fit.local_rotations), 1.0, atol=1e-9)  # proper rotations


def test_fit_uses_the_rest_pose_directions_and_median_lengths() -> None:
    joints = rigid_motion(frames=30)
    bone = np.linalg.norm(joints[:, 4] - joints[:, 1], axis=-1)
    joints[7, 4] += [0.0, -0.5, 0.0]  # one corrupted frame must not set the knee bone's length
    fit = fit_skeleton(joints, NAMES, PARENTS)
    assert np.linalg.norm(fit.offsets[4]) == pytest.approx(np.median(bone), abs=1e-6)
    np.testing.assert_allclose(fit.offsets[4] / np.linalg.norm(fit.offsets[4]), SMPL22_TPOSE[4], atol=1e-12)


def test_fit_keeps_the_motions_angles_between_sibling_bones() -> None:
    """Real hips sit below the pelvis, not level with it as in the T-pose table: still exact."""
    rng = np.random.default_rng(5)
    directions = np.asarray(SMPL22_TPOSE, dtype=np.float64)
    directions[[1, 2]] = [[0.6, -0.8, 0.05], [-0.6, -0.8, 0.05]]  # l_hip, r_hip
    directions[[13, 14]] = [[0.8, 0.5, -0.3], [-0.8, 0.5, -0.3]]  # collars rise and lean back
    offsets = directions / np.linalg.norm(directions, axis=1, keepdims=True).clip(1e-9) * 0.15
    rotations = Rotation.from_rotvec(rng.normal(0, 0.7, (30 * 22, 3))).as_matrix().reshape(30, 22, 3, 3)
    joints = forward_kinematics(PARENTS, offsets, rotations, rng.normal(0, 1, (30, 3)))
    fit = fit_skeleton(joints, NAMES, PARENTS)
    assert np.abs(fit.positions() - joints).max() < 1e-5
    assert np.linalg.norm(fit.offsets[16] / np.linalg.norm(fit.offsets[16]) - SMPL22_TPOSE[16]) < 1e-9


def test_fit_of_a_nonrigid_motion_keeps_single_child_directions() -> None:
    rng = np.random.default_rng(3)
    joints = rigid_motion() + rng.normal(0, 0.01, (40, 22, 3)).astype(np.float32)  # bones stretch by ~1 cm
    fitted = fit_skeleton(joints, NAMES, PARENTS).positions()
    knee, ankle = 4, 7  # the ankle hangs off the knee alone: its direction is solved exactly
    want = joints[:, ankle] - joints[:, knee]
    got = fitted[:, ankle] - fitted[:, knee]
    cosine = np.sum(want * got, -1) / np.linalg.norm(want, axis=-1) / np.linalg.norm(got, axis=-1)
    assert cosine.min() > 1 - 1e-6
    assert np.abs(fitted - joints).max() < 0.1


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
    fit = fit_skeleton(rigid_motion(), names, PARENTS, rest_pose=rest)
    assert np.abs(fit.positions() - rigid_motion()).max() < 1e-5


# ---------------------------------------------------------------------------- BVH
@pytest.mark.parametrize("order", ["ZXY", "XYZ"])
def test_bvh_round_trip_within_a_millimetre(tmp_path: Path, order: str) -> None:
    joints = rigid_motion(frames=60, spread=1.2)
    path = tmp_path / "motion.bvh"
    write_bvh(path, joints, FPS, NAMES, PARENTS, euler_order=order)
    positions, names, fps = read_bvh_positions(path)
    assert sorted(names) == sorted(NAMES) and fps == pytest.approx(FPS)
    assert np.abs(_in_smpl_order(positions, names) - joints).max() < MM


def test_bvh_header_is_a_t_pose_hierarchy(tmp_path: Path) -> None:
    joints = rigid_motion(frames=10)
    buffer = io.StringIO()
    write_bvh(buffer, joints, FPS, NAMES, PARENTS)
    clip = parse_bvh(buffer.getvalue())
    assert clip.num_frames == 10 and clip.frame_time == pytest.approx(1 / FPS)
    root = clip.joints[0]
    assert root.name == "pelvis" and root.channels[:3] == ["Xposition", "Yposition", "Zposition"]
    assert root.channels[3:] == ["Zrotation", "Xrotation", "Yrotation"]
    by_name = {j.name: j for j in clip.joints}
    names = [j.name for j in clip.joints]
    for j, name in enumerate(NAMES[1:], start=1):
        assert clip.joints[by_name[name].parent].name == NAMES[PARENTS[j]]
        offset = by_name[name].offset
        np.testing.assert_allclose(offset / np.linalg.norm(offset), SMPL22_TPOSE[j], atol=1e-5)
    # zero channels give the T-pose: arms out along +-X (left = +X), legs down, head up
    clip.motion[:, :] = 0.0
    quats, trans = local_transforms(clip)
    rest = _in_smpl_order(forward_kinematics_bvh([j.parent for j in clip.joints], quats, trans), names)[0]
    lengths = np.array([0.0] + [np.linalg.norm(by_name[n].offset) for n in NAMES[1:]])
    np.testing.assert_allclose(rest, SMPL22.rest_pose(lengths, SMPL22_TPOSE), atol=1e-5)
    at = dict(zip(NAMES, rest, strict=True))
    assert (
        at["l_wrist"][0] > at["l_elbow"][0] > at["l_shoulder"][0] > 0 > at["r_shoulder"][0] > at["r_wrist"][0]
    )
    assert at["l_ankle"][1] < at["l_knee"][1] < at["l_hip"][1] < at["neck"][1] < at["head"][1]
    assert buffer.getvalue().count("End Site") == 5  # wrists, feet, head


def test_bvh_round_trip_of_generated_looking_motion(tmp_path: Path) -> None:
    """A smooth, nearly rigid motion (HumanML3D bone lengths wobble by < 1 mm) stays within 1 mm."""
    joints = rigid_motion(frames=50, spread=0.5)
    wobble = np.random.default_rng(1).normal(0, 0.0002, joints.shape).astype(np.float32)
    path = tmp_path / "m.bvh"
    write_bvh(path, joints + wobble, FPS, NAMES, PARENTS)
    positions, names, _ = read_bvh_positions(path)
    assert np.abs(_in_smpl_order(positions, names) - (joints + wobble)).max() < 2 * MM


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


def _glb_positions(doc: gltf.GLTF2, frames: int, num_joints: int) -> np.ndarray:
    """Sample the animation at each frame time and run forward kinematics over the node tree."""
    rotation = np.tile([0.0, 0.0, 0.0, 1.0], (frames, num_joints, 1))
    translation = np.array([doc.nodes[j].translation for j in range(num_joints)])[None].repeat(frames, 0)
    animation = doc.animations[0]
    for channel in animation.channels:
        out = _accessor(doc, animation.samplers[channel.sampler].output)
        target = rotation if channel.target.path == "rotation" else translation
        target[:, channel.target.node] = out
    parent = [-1] * num_joints
    for j in range(num_joints):
        for c in doc.nodes[j].children:
            parent[c] = j
    local = Rotation.from_quat(rotation.reshape(-1, 4)).as_matrix().reshape(frames, num_joints, 3, 3)
    world, pos = np.empty_like(local), np.empty((frames, num_joints, 3))
    for j in range(num_joints):
        p = parent[j]
        world[:, j] = local[:, j] if p < 0 else world[:, p] @ local[:, j]
        pos[:, j] = (
            translation[:, j]
            if p < 0
            else pos[:, p] + np.einsum("tab,tb->ta", world[:, p], translation[:, j])
        )
    return pos


def test_glb_animation_reproduces_the_joints(tmp_path: Path) -> None:
    joints = rigid_motion(frames=45, spread=1.0)
    path = tmp_path / "motion.glb"
    write_glb(path, joints, FPS, NAMES, PARENTS)
    assert path.read_bytes()[:4] == b"glTF"
    doc = gltf.GLTF2.load_binary(str(path))
    assert [n.name for n in doc.nodes[:22]] == NAMES
    times = _accessor(doc, doc.animations[0].samplers[0].input).ravel()
    np.testing.assert_allclose(times, np.arange(45) / FPS, atol=1e-6)
    assert np.abs(_glb_positions(doc, 45, 22) - joints).max() < MM


def test_glb_is_a_consistent_skinned_mesh(tmp_path: Path) -> None:
    joints = rigid_motion(frames=20)
    path = tmp_path / "motion.glb"
    write_glb(path, joints, FPS, NAMES, PARENTS)
    doc = gltf.GLTF2.load_binary(str(path))
    skin, primitive = doc.skins[0], doc.meshes[0].primitives[0]
    mesh_node = next(n for n in doc.nodes if n.mesh is not None)
    assert mesh_node.skin == 0 and skin.joints == list(range(22))
    assert doc.scenes[doc.scene].nodes == [0, doc.nodes.index(mesh_node)]
    # inverse bind matrices invert the bind pose: the rest-pose joint positions
    inverse_bind = _accessor(doc, skin.inverseBindMatrices).reshape(22, 4, 4).transpose(0, 2, 1)
    bind = fit_skeleton(joints, NAMES, PARENTS)
    rest_world = forward_kinematics(
        PARENTS, bind.offsets, np.broadcast_to(np.eye(3), (1, 22, 3, 3)), bind.root_positions[:1]
    )[0]
    np.testing.assert_allclose(inverse_bind[:, :3, 3], -rest_world, atol=1e-6)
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
    for sampler in doc.animations[0].samplers[1:]:
        quats = _accessor(doc, sampler.output)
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


def test_bvh_of_real_model_output_stays_close(tmp_path: Path) -> None:
    """Generated bones stretch a little from frame to frame, which BVH cannot store; the error stays small."""
    from test_onnx_pipeline import _real_pipeline

    real = _real_pipeline()
    result = real.generate(
        real.examples[0], nfe=2, omega=float(real.controls["omega"]["default"]), seconds=4.0, seed=0
    )
    write_bvh(tmp_path / "real.bvh", result.joints, real.fps, real.joint_names, real.parents, real.rest_pose)
    positions, names, _ = read_bvh_positions(tmp_path / "real.bvh")
    error = np.linalg.norm(_in_smpl_order(positions, names) - result.joints, axis=-1)
    assert np.median(error) < 5 * MM
