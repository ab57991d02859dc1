"""Fit a skeleton to joint positions: per-frame local rotations and translations.

BVH and glTF store a motion as joint rotations and parent-relative translations, while the model
outputs positions. This module is the one place in Python that turns positions into those
transforms; the BVH and GLB writers only serialise its result. It follows the browser's solver
(web/src/render/boneSolver.ts) rule for rule, so that a file written by `mlct generate` and one
downloaded from the web page hold the same numbers (tests/vectors/motion_export.json checks it).

Conventions: rotations are 3x3 matrices acting on column vectors; a joint's local rotation is
relative to its parent's world rotation and is the identity in the rest pose. Each frame also
carries every joint's translation from its parent (in the parent's frame): generated bones
stretch by centimetres from frame to frame, which fixed offsets cannot follow, so forward
kinematics of (rotations, translations) puts every joint exactly on its generated position.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mlct.data.features import quat_wxyz_to_matrix
from mlct.data.skeleton import LAYOUTS, SMPL22, SMPL22_TPOSE

_TINY = 1e-9  # rest vectors shorter than this (metres) have no usable direction
MIN_BONE_LENGTH_M = 1e-6  # a target bone this short has no direction: the solver ignores it (as the web's)
# a bone whose direction is within 45 degrees of forward takes up, not forward, as its roll reference
_ROLL_SWITCH = np.sqrt(0.5)


@dataclass(frozen=True)
class SkeletonFit:
    """A motion as bone transforms.

    offsets: (J, 3) metres, the bind pose: each joint's median translation from its parent; the
        root's is (0, height, 0) with the lowest joint on the floor.
    local_rotations: (T, J, 3, 3), identity in the bind pose.
    translations: (T, J, 3) metres, each joint's offset from its parent in the parent's frame;
        the root's is its world position.
    """

    parents: tuple[int, ...]
    offsets: np.ndarray
    local_rotations: np.ndarray
    translations: np.ndarray

    @property
    def root_positions(self) -> np.ndarray:
        return self.translations[:, 0]

    def children(self, joint: int) -> list[int]:
        return [c for c, p in enumerate(self.parents) if p == joint]

    def positions(self) -> np.ndarray:
        """(T, J, 3) world positions by forward kinematics: the motion as a BVH/GLB reader sees it."""
        return forward_kinematics(self.parents, self.translations, self.local_rotations)

    def bind_positions(self) -> np.ndarray:
        """(J, 3) world positions of the joints in the bind pose (identity rotations)."""
        return forward_kinematics(self.parents, self.offsets, np.eye(3)[None, None])[0]


def validate_motion(joints: np.ndarray, joint_names: Sequence[str], parents: Sequence[int]) -> np.ndarray:
    """Check a (T, J, 3) motion against its skeleton description; returns float64 positions."""
    arr = np.asarray(joints)
    if arr.ndim != 3 or arr.shape[2] != 3:
        raise ValueError(f"joints must have shape (frames, joints, 3), got {arr.shape}")
    if arr.shape[0] < 1:
        raise ValueError("joints must have at least one frame")
    if not np.all(np.isfinite(arr)):
        raise ValueError("joints contain NaN or infinite values")
    if len(joint_names) != arr.shape[1] or len(parents) != arr.shape[1]:
        raise ValueError(
            f"joints has {arr.shape[1]} joints but joint_names has {len(joint_names)} "
            f"and parents has {len(parents)}"
        )
    if len(set(joint_names)) != len(joint_names) or any(
        not n or any(ch.isspace() for ch in n) for n in joint_names
    ):
        raise ValueError("joint_names must be unique, non-empty and free of whitespace")
    if parents[0] != -1 or any(not 0 <= p < j for j, p in enumerate(parents) if j > 0):
        # topological order lets every loop below visit a parent before its children
        raise ValueError(
            f"parents must start with -1 and list each parent before its child, got {list(parents)}"
        )
    return arr.astype(np.float64)


def rest_directions(
    joint_names: Sequence[str], parents: Sequence[int], rest_pose: np.ndarray | None
) -> np.ndarray:
    """(J, 3) unit direction of each bone (parent -> joint) in the rest pose; row 0 is zeros.

    rest_pose: (J, 3) rest positions (manifest.motion.rest_pose). Without it, the layout in
    mlct.data.skeleton with the same joint names supplies the directions: its T-pose where it has one
    (SMPL22_TPOSE, the manifest's directions), else its raw offsets.
    """
    if rest_pose is None:
        layout = next((lay for lay in LAYOUTS.values() if tuple(joint_names) == lay.joint_names), None)
        if layout is None:
            raise ValueError(
                "no known skeleton has these joint names: pass rest_pose (J x 3 T-pose positions)"
            )
        tpose = SMPL22_TPOSE if layout is SMPL22 else layout.raw_offsets
        directions = np.asarray(tpose, dtype=np.float64)
    else:
        pose = np.asarray(rest_pose, dtype=np.float64)
        if pose.shape != (len(parents), 3):
            raise ValueError(f"rest_pose must have shape ({len(parents)}, 3), got {pose.shape}")
        directions = np.zeros_like(pose)
        directions[1:] = pose[1:] - pose[list(parents[1:])]
    lengths = np.linalg.norm(directions[1:], axis=1)
    if np.any(lengths < _TINY):
        bad = [joint_names[j + 1] for j in np.flatnonzero(lengths < _TINY)]
        raise ValueError(f"rest pose has zero-length bones ending at {bad}")
    directions[1:] /= lengths[:, None]
    return directions


def shortest_arc(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(..., 3, 3) the smallest rotation taking unit vectors a to b (both (..., 3))."""
    cross = np.cross(a, b)
    dot = np.sum(a * b, axis=-1)
    # quaternion (w = 1 + a.b, xyz = a x b), normalised: half the angle between a and b
    quat = np.concatenate([(1.0 + dot)[..., None], cross], axis=-1)
    opposite = quat[..., 0] < 1e-8
    if np.any(opposite):  # a = -b: any axis perpendicular to a works; take the best-conditioned one
        a_op = a[opposite]
        helper = np.where(np.abs(a_op[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
        axis = np.cross(a_op, helper)
        quat[opposite] = np.concatenate([np.zeros((len(axis), 1)), axis], axis=-1)
    return quat_wxyz_to_matrix(quat / np.linalg.norm(quat, axis=-1, keepdims=True))


def kabsch(rest: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(T, 3, 3) rotations R minimising sum_k |R rest_k - target_tk|^2.

    rest: (K, 3) or (T, K, 3) and target: (T, K, 3) (or (1, K, 3)), K >= 2 vectors, not all collinear.
    The same optimum as Horn's quaternion method, which the browser uses (bestFitRotation.ts).
    """
    rest = rest[None] if rest.ndim == 2 else rest
    h = np.einsum("tki,tkj->tij", *np.broadcast_arrays(rest, target))  # (T, 3, 3) cross-covariance
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(vt.transpose(0, 2, 1) @ u.transpose(0, 2, 1)))
    d[d == 0] = 1.0
    fix = np.broadcast_to(np.eye(3), h.shape).copy()
    fix[:, 2, 2] = d  # keep a proper rotation (det +1), never a reflection
    return vt.transpose(0, 2, 1) @ fix @ u.transpose(0, 2, 1)


def _aim(rest: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(T, 3, 3) local rotations aiming unit rest directions (K, 3) at target vectors (T, K, 3).

    Targets shorter than MIN_BONE_LENGTH_M are left out frame by frame; no target left: identity.
    """
    frames, count = target.shape[:2]
    length = np.linalg.norm(target, axis=-1)
    unit = target / np.maximum(length, MIN_BONE_LENGTH_M)[..., None]
    usable = length >= MIN_BONE_LENGTH_M
    out = np.broadcast_to(np.eye(3), (frames, 3, 3)).copy()
    full = usable.all(axis=1)
    if count == 1:
        out[full] = shortest_arc(np.broadcast_to(rest[0], unit[full, 0].shape), unit[full, 0])
    else:
        out[full] = kabsch(rest, unit[full])
    for t in np.flatnonzero(~full):  # rare frames with coincident joints: aim what is left
        keep = np.flatnonzero(usable[t])
        if len(keep) == 1:
            out[t] = shortest_arc(rest[keep[0]], unit[t, keep[0]])
        elif len(keep) > 1:
            out[t] = kabsch(rest[keep], unit[t : t + 1, keep])[0]
    return out


def fit_skeleton(
    joints: np.ndarray,
    joint_names: Sequence[str],
    parents: Sequence[int],
    rest_pose: np.ndarray | None = None,
) -> SkeletonFit:
    """Solve local rotations and translations so that forward kinematics reproduces `joints`.

    Parents first, each joint's local rotation aims its bones at its children, with directions
    taken into the parent's solved frame: one child, the shortest arc from the rest direction to
    the target (the bone inherits the parent's twist); several children (pelvis, spine3), the
    best-fit rotation over all of them (which also gives the root its heading from the hips); no
    children (head, wrists, feet), the identity. Each joint's translation is then its generated
    offset from the parent in the parent's frame, which makes the fit exact at every frame.
    """
    pos = validate_motion(joints, joint_names, parents)
    parents = tuple(int(p) for p in parents)
    frames, num_joints = pos.shape[:2]
    directions = rest_directions(joint_names, parents, rest_pose)
    local = np.broadcast_to(np.eye(3), (frames, num_joints, 3, 3)).copy()
    world = local.copy()
    translations = pos.copy()
    for j in range(num_joints):
        p = parents[j]
        parent_world = world[:, p] if p >= 0 else np.broadcast_to(np.eye(3), (frames, 3, 3))
        if p >= 0:
            translations[:, j] = np.einsum("tba,tb->ta", parent_world, pos[:, j] - pos[:, p])  # R_p^T v
        kids = [c for c in range(num_joints) if parents[c] == j]
        if kids:
            observed = pos[:, kids] - pos[:, j : j + 1]  # (T, K, 3) world bone vectors
            in_parent = np.einsum("tba,tkb->tka", parent_world, observed)
            local[:, j] = _aim(directions[kids], in_parent)
        world[:, j] = parent_world @ local[:, j]
    return SkeletonFit(
        parents=parents,
        offsets=bind_offsets(parents, translations),
        local_rotations=local,
        translations=translations,
    )


def bind_offsets(parents: Sequence[int], translations: np.ndarray) -> np.ndarray:
    """(J, 3) per joint and axis the median translation over frames (one stretched frame cannot
    set a bone), the root moved to x = z = 0 at the height that puts the lowest joint on the floor."""
    offsets = np.median(translations, axis=0)
    offsets[0] = 0.0
    heights = forward_kinematics(parents, offsets, np.eye(3)[None, None])[0, :, 1]
    offsets[0, 1] = -heights.min()
    return offsets


def forward_kinematics(
    parents: Sequence[int], translations: np.ndarray, local_rotations: np.ndarray
) -> np.ndarray:
    """(T, J, 3) world positions from translations (T, J, 3) or (J, 3) (the root's is its world
    position) and local rotations (T, J, 3, 3); either may broadcast over frames or joints."""
    frames = max(np.shape(translations)[0] if np.ndim(translations) == 3 else 1, local_rotations.shape[0])
    num_joints = len(parents)
    trans = np.broadcast_to(translations, (frames, num_joints, 3))
    rot = np.broadcast_to(local_rotations, (frames, num_joints, 3, 3))
    world = np.empty((frames, num_joints, 3, 3))
    pos = np.empty((frames, num_joints, 3))
    for j, p in enumerate(parents):
        if p < 0:
            world[:, j] = rot[:, j]
            pos[:, j] = trans[:, j]
        else:
            world[:, j] = world[:, p] @ rot[:, j]
            pos[:, j] = pos[:, p] + np.einsum("tab,tb->ta", world[:, p], trans[:, j])
    return pos


def bone_directions(parents: Sequence[int], bind_positions: np.ndarray) -> np.ndarray:
    """(J, 3) unit direction each bone points in, in the bind pose: to its child, to the mean of its
    children where it has several (the rule of Blender's BVH importer), along its incoming bone
    where it has none (leaves: head, wrists, feet). A lone joint points up."""
    num_joints = len(parents)
    out = np.zeros((num_joints, 3))
    for j in range(num_joints):
        kids = [c for c in range(num_joints) if parents[c] == j]
        if kids:
            v = bind_positions[kids].mean(axis=0) - bind_positions[j]
        elif parents[j] >= 0:
            v = bind_positions[j] - bind_positions[parents[j]]
        else:
            v = np.zeros(3)
        length = np.linalg.norm(v)
        out[j] = v / length if length > MIN_BONE_LENGTH_M else (0.0, 1.0, 0.0)
    return out


def bone_frames(directions: np.ndarray) -> np.ndarray:
    """(J, 3, 3) world rotations whose +Y axis is each bone's direction (the bone axis of Blender's
    glTF importer) and whose +Z leans forward (+Z), or up (+Y) for bones within 45 degrees of
    forward or backward (the feet), so the frames never flip with a small change of direction."""
    y = directions / np.linalg.norm(directions, axis=-1, keepdims=True)
    reference = np.where(np.abs(y[:, 2:3]) < _ROLL_SWITCH, [[0.0, 0.0, 1.0]], [[0.0, 1.0, 0.0]])
    z = reference - np.sum(reference * y, axis=-1, keepdims=True) * y
    z /= np.linalg.norm(z, axis=-1, keepdims=True)
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=-1)  # columns: the frame's axes in world coordinates
