"""Fit a rigid skeleton (fixed bone offsets + per-frame local rotations) to joint positions.

BVH and glTF both store a motion as fixed offsets and joint rotations, while the model
outputs positions. This module is the one place that turns positions into rotations; the
BVH and GLB writers only serialise its result.

Conventions: rotations are 3x3 matrices acting on column vectors; a joint's local rotation is
relative to its parent's global rotation, and every rotation is the identity in the rest
pose, so the rest pose is given by the offsets alone.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mlct.skeleton import LAYOUTS, SMPL22, SMPL22_TPOSE

_TINY = 1e-9  # vectors shorter than this (metres) have no usable direction


@dataclass(frozen=True)
class SkeletonFit:
    """A motion as a rigid skeleton.

    offsets: (J, 3) metres, each joint relative to its parent in the rest pose (root: zeros).
    local_rotations: (T, J, 3, 3), identity in the rest pose.
    root_positions: (T, 3) metres, the root joint's world position.
    """

    parents: tuple[int, ...]
    offsets: np.ndarray
    local_rotations: np.ndarray
    root_positions: np.ndarray

    def children(self, joint: int) -> list[int]:
        return [c for c, p in enumerate(self.parents) if p == joint]

    def positions(self) -> np.ndarray:
        """(T, J, 3) world positions by forward kinematics: the motion as a BVH/GLB reader sees it."""
        return forward_kinematics(self.parents, self.offsets, self.local_rotations, self.root_positions)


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
    """(J, 3) unit direction of each bone (parent -> joint) in the T-pose; row 0 is zeros.

    rest_pose: (J, 3) T-pose positions (manifest.motion.rest_pose). Without it, the layout
    in mlct.skeleton with the same joint names supplies the directions: its T-pose where it
    has one (SMPL22_TPOSE), else its raw offsets.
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
    # quaternion (xyz = a x b, w = 1 + a.b), normalised: half the angle between a and b
    quat = np.concatenate([cross, (1.0 + dot)[..., None]], axis=-1)
    opposite = quat[..., 3] < 1e-8
    if np.any(opposite):  # a = -b: any axis perpendicular to a works; take the best-conditioned one
        a_op = a[opposite]
        helper = np.where(np.abs(a_op[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
        axis = np.cross(a_op, helper)
        quat[opposite] = np.concatenate([axis, np.zeros((len(axis), 1))], axis=-1)
    return quaternion_to_matrix(quat / np.linalg.norm(quat, axis=-1, keepdims=True))


def kabsch(rest: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(T, 3, 3) rotations R minimising sum_k |R rest_k - target_tk|^2.

    rest: (K, 3) or (T, K, 3) and target: (T, K, 3) (or (1, K, 3)), K >= 2 vectors, not all collinear.
    """
    rest = rest[None] if rest.ndim == 2 else rest
    h = np.einsum("tki,tkj->tij", *np.broadcast_arrays(rest, target))  # (T, 3, 3) cross-covariance
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(vt.transpose(0, 2, 1) @ u.transpose(0, 2, 1)))
    d[d == 0] = 1.0
    fix = np.broadcast_to(np.eye(3), h.shape).copy()
    fix[:, 2, 2] = d  # keep a proper rotation (det +1), never a reflection
    return vt.transpose(0, 2, 1) @ fix @ u.transpose(0, 2, 1)


def sibling_directions(observed: np.ndarray, tpose: np.ndarray, iterations: int = 2) -> np.ndarray:
    """(K, 3) rest directions for the K >= 2 children of one joint: the motion's own (rigid) layout
    of those bones, turned as a whole to match the T-pose directions as well as it can.

    A table's T-pose (hips along +-X, say) rarely has the angles between sibling bones that the
    motion has (hips a little below the pelvis); fitting one rotation to mismatched siblings
    would leave centimetres of error at every descendant.
    observed: (T, K, 3) unit bone vectors; tpose: (K, 3) unit directions.
    """
    template = observed[0]
    for _ in range(iterations):  # Procrustes mean: align every frame to the estimate, average
        aligned = np.einsum("tab,tkb->tka", kabsch(observed, template[None]), observed)
        template = _unit(aligned.mean(axis=0), tpose)
    turn = kabsch(template, tpose[None])[0]
    return template @ turn.T


def quaternion_to_matrix(q: np.ndarray) -> np.ndarray:
    """(..., 4) unit quaternions (x, y, z, w) -> (..., 3, 3)."""
    x, y, z, w = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def _unit(v: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """Normalise (..., 3) vectors; those too short to have a direction take `fallback`."""
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.where(norm > _TINY, v / np.maximum(norm, _TINY), fallback)


def fit_skeleton(
    joints: np.ndarray,
    joint_names: Sequence[str],
    parents: Sequence[int],
    rest_pose: np.ndarray | None = None,
) -> SkeletonFit:
    """Solve offsets and local rotations so that forward kinematics reproduces `joints`.

    1. Bone lengths: the median over frames, so one bad frame cannot stretch a bone.
    2. Offsets: T-pose direction x length; the children of one joint keep the motion's angles
       between them (sibling_directions), so that one rotation can fit them all.
    3. Rotations, parents first: a joint with one child takes the shortest arc, in its
       parent's frame, from the rest to the observed bone direction (positions are then exact up
       to bone length, whatever the twist); a joint with several children (pelvis, spine3)
       takes the rotation that best fits all its bone directions (Kabsch), exact for a rigid
       skeleton; a leaf keeps its parent's orientation.
    """
    pos = validate_motion(joints, joint_names, parents)
    parents = tuple(int(p) for p in parents)
    frames, num_joints = pos.shape[:2]
    directions = rest_directions(joint_names, parents, rest_pose)
    for j in range(num_joints):  # several children: keep their angles to each other from the motion
        kids = [c for c in range(num_joints) if parents[c] == j]
        if len(kids) > 1:
            observed = _unit(pos[:, kids] - pos[:, j : j + 1], directions[kids])
            directions[kids] = sibling_directions(observed, directions[kids])

    # 1-2. offsets from median bone lengths
    offsets = np.zeros((num_joints, 3))
    for j in range(1, num_joints):
        length = np.median(np.linalg.norm(pos[:, j] - pos[:, parents[j]], axis=-1))
        offsets[j] = directions[j] * length

    # 3. rotations, parents before children
    local = np.broadcast_to(np.eye(3), (frames, num_joints, 3, 3)).copy()
    world = local.copy()
    for j in range(num_joints):
        parent_world = world[:, parents[j]] if j > 0 else np.broadcast_to(np.eye(3), (frames, 3, 3))
        kids = [c for c in range(num_joints) if parents[c] == j]
        if kids:
            observed = pos[:, kids] - pos[:, j : j + 1]  # (T, K, 3) world bone vectors
            in_parent = np.einsum("tba,tkb->tka", parent_world, observed)  # R_parent^T v
            target = _unit(in_parent, directions[kids])
            if len(kids) == 1:
                local[:, j] = shortest_arc(
                    np.broadcast_to(directions[kids[0]], target[:, 0].shape), target[:, 0]
                )
            else:
                local[:, j] = kabsch(directions[kids], target)
        world[:, j] = parent_world @ local[:, j]
    return SkeletonFit(
        parents=parents, offsets=offsets, local_rotations=local, root_positions=pos[:, 0].copy()
    )


def forward_kinematics(
    parents: Sequence[int], offsets: np.ndarray, local_rotations: np.ndarray, root_positions: np.ndarray
) -> np.ndarray:
    """(T, J, 3) world positions from offsets (J, 3), local rotations (T, J, 3, 3), root (T, 3)."""
    frames, num_joints = local_rotations.shape[:2]
    world = np.empty_like(local_rotations)
    pos = np.empty((frames, num_joints, 3))
    for j, p in enumerate(parents):
        if p < 0:
            world[:, j] = local_rotations[:, j]
            pos[:, j] = root_positions + offsets[j]
        else:
            world[:, j] = world[:, p] @ local_rotations[:, j]
            pos[:, j] = pos[:, p] + world[:, p] @ offsets[j]
    return pos
