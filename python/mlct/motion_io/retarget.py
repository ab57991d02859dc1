"""Retarget our joints onto a character rig (mlct.motion_io.rig) with rotations alone.

The rig keeps its own bone lengths, so only directions carry over: each bone one of our joints
drives turns from its rest direction to our bone's, with the rules of mlct.motion_io.rigid_fit: a
joint with one child aims it by the shortest arc; with several (pelvis, spine3) it aims the one
that continues its bone (the spine, the neck) exactly and twists about it to best fit the others
(the hips' left-right line, the collars). A rig has no branch joints, so those other children sit
at the rig's rest offsets: their error is the change, over the motion, of the angle our motion
makes between them and the main child. Bones between two driven ones (UE5's spine_02) and below
them (toes, fingers, twist bones) keep their rest rotation, so the drive aims through them at the
next driven bone. The root bone alone moves: it carries our pelvis, scaled by the ratio of the
rig's leg length to ours, so the feet stay on the floor of a character of any size.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mlct.data.skeleton import SMPL22
from mlct.motion_io.rig import Rig
from mlct.motion_io.rigid_fit import aim_children, main_children
from mlct.motion_io.skeleton_fit import forward_kinematics, validate_motion


@dataclass(frozen=True)
class RigMotion:
    """local_rotations: (T, B, 3, 3) in the rig's axes, the identity in its rest pose.
    root_positions: (T, 3) the root bone's head in rig units and axes. scale: rig leg / our leg."""

    rig: Rig
    local_rotations: np.ndarray
    root_positions: np.ndarray
    scale: float

    def positions(self) -> np.ndarray:
        """(T, B, 3) bone heads in rig units and axes: what a reader of the files sees."""
        translations = np.broadcast_to(self.rig.offsets(), (len(self.root_positions), *self.rig.rest.shape))
        translations = translations.copy()
        translations[:, 0] = self.root_positions
        return forward_kinematics(self.rig.parents, translations, self.local_rotations)

    def positions_metres(self) -> np.ndarray:
        """positions() in metres, Y up, facing +Z (ours), for comparing with the joints."""
        return self.positions() @ self.rig.axes.T * self.rig.unit_to_metres

    def rotations_metres(self) -> np.ndarray:
        """local_rotations in our axes (glTF's: Y up, +Z forward)."""
        a = self.rig.axes
        return a @ self.local_rotations @ a.T


def leg_length_m(joints: np.ndarray) -> float:
    """Hip to knee to ankle over (T, 22, 3) joints, metres: the median bone lengths, both legs' mean."""
    lengths = SMPL22.bone_lengths(joints)
    return float(np.mean([lengths[SMPL22.index(f"{s}_{j}")] for s in "lr" for j in ("knee", "ankle")]) * 2)


def retarget(joints: np.ndarray, rig: Rig) -> RigMotion:
    """Rotations of every rig bone and the root's position for (T, 22, 3) joints, metres, Y up."""
    pos = validate_motion(joints, SMPL22.joint_names, SMPL22.parents)
    frames, num_bones = len(pos), len(rig.bones)
    rest = rig.rest_metres()
    bone_of = [rig.joints[name] for name in SMPL22.joint_names]
    joint_of = {b: j for j, b in enumerate(bone_of)}
    vectors = np.zeros((SMPL22.num_joints, 3))  # each of our bones in the rig's rest pose
    for j, p in enumerate(SMPL22.parents):
        if p >= 0:
            vectors[j] = rest[bone_of[j]] - rest[bone_of[p]]
    lengths = np.linalg.norm(vectors, axis=1)
    if np.any(lengths[1:] < 1e-9):
        flat = [SMPL22.joint_names[j] for j in range(1, SMPL22.num_joints) if lengths[j] < 1e-9]
        raise ValueError(f"rig {rig.name}: the bones for {', '.join(flat)} sit on their parents' heads")
    directions = vectors / np.maximum(lengths, 1e-9)[:, None]
    main = main_children(SMPL22.parents, directions)
    eye = np.broadcast_to(np.eye(3), (frames, 3, 3))
    local = np.broadcast_to(np.eye(3), (frames, num_bones, 3, 3)).copy()
    world = local.copy()

    for b in range(num_bones):
        parent_world = world[:, rig.parents[b]] if rig.parents[b] >= 0 else eye
        j = joint_of.get(b)
        kids = [] if j is None else [c for c, p in enumerate(SMPL22.parents) if p == j]
        if kids:
            local[:, b] = aim_children(parent_world, pos, j, kids, main[j], directions)
        world[:, b] = parent_world @ local[:, b]
    scale = rig.leg_length_m() / leg_length_m(pos)
    pelvis = bone_of[0]
    # the bones above the pelvis bone keep their rest rotation, so the pelvis sits at a fixed offset
    root = scale * pos[:, 0] - (rest[pelvis] - rest[0])
    a = rig.axes
    return RigMotion(
        rig=rig,
        local_rotations=a.T @ local @ a,
        root_positions=root @ a / rig.unit_to_metres,
        scale=float(scale),
    )
