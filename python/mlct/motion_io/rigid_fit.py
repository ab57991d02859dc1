"""Fit a skeleton of fixed bone lengths to joint positions with rotations alone.

A cleaned motion (mlct.inference.cleanup) keeps every bone at one length, so it needs no
per-joint translations: fixed OFFSETs and rotations reproduce it, and a BVH file of it reads the
same in every importer (three.js's BVHLoader adds position channels to the OFFSETs where Blender
replaces them, so files with position channels below the root read differently).

One rotation per joint cannot aim several children at once when the angles between them change
(pelvis -> hips and spine, spine3 -> neck and collars). So a joint with several children keeps one
of them as its direct child, the one that continues its own bone (for the root, the one pointing
up): its rotation aims that child exactly, twisted about the child's direction to best fit the
others. Every other child hangs from a branch joint at the parent's position (OFFSET zero), whose
rotation aims that one child. web/src/export/rigidBones.ts is the TypeScript twin, rule for rule.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mlct.data.features import quat_wxyz_to_matrix
from mlct.motion_io.skeleton_fit import MIN_BONE_LENGTH_M, _aim, rest_directions, validate_motion

# a bone whose length changes by more than this over the motion (metres) cannot be written with
# fixed OFFSETs; the clean-up's change by float rounding only (~1e-7 m)
MAX_LENGTH_CHANGE_M = 5e-5
UP = np.array([0.0, 1.0, 0.0])


def branch_name(parent: str, child: str) -> str:
    """The branch joint between a joint with several children and one of them."""
    return f"{parent}_to_{child}"


@dataclass(frozen=True)
class RigidFit:
    """A motion as fixed offsets and rotations over the motion's joints plus branch joints.

    parents: (J,) the motion's skeleton. main_child: per joint with several children the one that
        stays its direct child, else -1. offsets: (J, 3) each joint's fixed offset from its parent
        (rest direction times the bone's median length; root: zeros). local_rotations: (T, J, 3, 3)
        relative to the BVH parent (for a branched joint: its branch joint). branch_rotations:
        {joint: (T, 3, 3)} the local rotation of the branch joint above `joint`, relative to the
        joint's parent. root_positions: (T, 3).
    """

    parents: tuple[int, ...]
    main_child: tuple[int, ...]
    offsets: np.ndarray
    local_rotations: np.ndarray
    branch_rotations: dict[int, np.ndarray]
    root_positions: np.ndarray

    def children(self, joint: int) -> list[int]:
        return [c for c, p in enumerate(self.parents) if p == joint]

    def has_branch(self, joint: int) -> bool:
        return joint in self.branch_rotations

    def positions(self) -> np.ndarray:
        """(T, J, 3) world positions by forward kinematics: the motion as a BVH reader sees it."""
        frames = self.local_rotations.shape[0]
        world = np.empty_like(self.local_rotations)
        pos = np.empty((frames, len(self.parents), 3))
        for j, p in enumerate(self.parents):
            if p < 0:
                world[:, j] = self.local_rotations[:, j]
                pos[:, j] = self.root_positions
                continue
            above = world[:, p] @ self.branch_rotations[j] if self.has_branch(j) else world[:, p]
            world[:, j] = above @ self.local_rotations[:, j]
            pos[:, j] = pos[:, p] + above @ self.offsets[j]
        return pos


def main_children(parents: Sequence[int], directions: np.ndarray) -> tuple[int, ...]:
    """Per joint with several children the child whose rest direction is closest to the joint's
    own (the root's: up), i.e. the one that continues its bone; -1 elsewhere."""
    out = []
    for j, p in enumerate(parents):
        kids = [c for c, q in enumerate(parents) if q == j]
        if len(kids) < 2:
            out.append(-1)
            continue
        incoming = directions[j] if p >= 0 else UP
        out.append(max(kids, key=lambda c: float(directions[c] @ incoming)))  # first of ties
    return tuple(out)


def fixed_lengths(pos: np.ndarray, joint_names: Sequence[str], parents: Sequence[int]) -> np.ndarray:
    """(J,) each bone's median length; refuses a motion whose bones change length."""
    lengths = np.zeros(len(parents))
    for j, p in enumerate(parents):
        if p < 0:
            continue
        per_frame = np.linalg.norm(pos[:, j] - pos[:, p], axis=-1)
        lengths[j] = np.median(per_frame)
        change = float(np.abs(per_frame - lengths[j]).max())
        if change > MAX_LENGTH_CHANGE_M:
            raise ValueError(
                f"bone {joint_names[p]}->{joint_names[j]} changes length by {change * 1e3:.2f} mm: "
                "a rotation-only BVH needs fixed bone lengths (a cleaned motion); write this one with "
                "per-joint positions"
            )
    return lengths


def aim_and_twist(
    rest_main: np.ndarray, target_main: np.ndarray, rest_others: np.ndarray, target_others: np.ndarray
) -> np.ndarray:
    """(T, 3, 3) rotations taking rest_main (3,) onto the direction of target_main (T, 3) exactly,
    turned about that direction by the angle that best fits rest_others (K, 3) to the directions
    of target_others (T, K, 3) (least squares over unit vectors; short targets left out)."""
    base = _aim(rest_main[None], target_main[:, None])
    length = np.linalg.norm(target_main, axis=-1)
    axis = target_main / np.maximum(length, MIN_BONE_LENGTH_M)[:, None]
    turned = np.einsum("tab,kb->tka", base, rest_others)
    others = np.linalg.norm(target_others, axis=-1)
    unit = target_others / np.maximum(others, MIN_BONE_LENGTH_M)[..., None]
    weight = (others >= MIN_BONE_LENGTH_M).astype(np.float64)
    along_p = np.einsum("tka,ta->tk", turned, axis)
    along_u = np.einsum("tka,ta->tk", unit, axis)
    sine = np.sum(weight * np.einsum("tka,ta->tk", np.cross(turned, unit), axis), axis=1)
    cosine = np.sum(weight * (np.sum(turned * unit, axis=-1) - along_p * along_u), axis=1)
    angle = np.where(length >= MIN_BONE_LENGTH_M, np.arctan2(sine, cosine), 0.0)
    return axis_angle(axis, angle) @ base


def axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(T, 3, 3) rotations by angle (T,) about unit axis (T, 3), from the unit quaternion."""
    half = 0.5 * angle
    quat = np.concatenate([np.cos(half)[:, None], np.sin(half)[:, None] * axis], axis=-1)
    return quat_wxyz_to_matrix(quat)


def aim_children(
    parent_world: np.ndarray, pos: np.ndarray, j: int, kids: list[int], main: int, directions: np.ndarray
) -> np.ndarray:
    """(T, 3, 3) joint j's local rotation under parent_world (T, 3, 3): one child, the shortest arc
    from its rest direction (directions: (J, 3) per child joint) to pos's; several, `main` aimed
    exactly and the turn about it that best fits the others."""

    def in_frame(c: int) -> np.ndarray:
        return np.einsum("tba,tb->ta", parent_world, pos[:, c] - pos[:, j])  # R^T v: the bone in the frame

    if len(kids) == 1:
        return _aim(directions[kids], in_frame(kids[0])[:, None])
    others = [c for c in kids if c != main]
    targets = np.stack([in_frame(c) for c in others], axis=1)
    return aim_and_twist(directions[main], in_frame(main), directions[others], targets)


def fit_rigid(
    joints: np.ndarray,
    joint_names: Sequence[str],
    parents: Sequence[int],
    rest_pose: np.ndarray | None = None,
) -> RigidFit:
    """Solve fixed offsets and rotations (with branch joints) that reproduce `joints`.

    Parents first: a joint with one child aims it by the shortest arc from its rest direction (as
    mlct.motion_io.skeleton_fit does); with several, it aims its main child exactly and twists to
    fit the others, and each other child's branch joint aims that child by the shortest arc.
    """
    pos = validate_motion(joints, joint_names, parents)
    parents = tuple(int(p) for p in parents)
    frames, num_joints = pos.shape[:2]
    directions = rest_directions(joint_names, parents, rest_pose)
    lengths = fixed_lengths(pos, joint_names, parents)
    main = main_children(parents, directions)
    eye = np.broadcast_to(np.eye(3), (frames, 3, 3))
    local = np.broadcast_to(np.eye(3), (frames, num_joints, 3, 3)).copy()
    world = local.copy()
    branches: dict[int, np.ndarray] = {}

    def in_frame(frame: np.ndarray, j: int, c: int) -> np.ndarray:
        return np.einsum("tba,tb->ta", frame, pos[:, c] - pos[:, j])  # R^T v: the bone in `frame`

    for j in range(num_joints):
        p = parents[j]
        parent_world = world[:, p] if p >= 0 else eye
        if j in branches:
            parent_world = parent_world @ branches[j]
        kids = [c for c in range(num_joints) if parents[c] == j]
        if kids:
            local[:, j] = aim_children(parent_world, pos, j, kids, main[j], directions)
        world[:, j] = parent_world @ local[:, j]
        for c in kids:
            if c != main[j] and len(kids) > 1:
                branches[c] = _aim(directions[[c]], in_frame(world[:, j], j, c)[:, None])
    offsets = directions * lengths[:, None]
    offsets[0] = 0.0
    return RigidFit(parents, main, offsets, local, branches, pos[:, 0].copy())
