"""The 22-joint SMPL skeleton of HumanML3D (and KIT-ML's 21 joints): names, parents, chains.

The one home of the joint layout; export writes it into the model manifest for TypeScript.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FPS = 20  # HumanML3D's frame rate
MAX_FRAMES = 196  # HumanML3D's longest motion (9.8 s)


@dataclass(frozen=True)
class SkeletonLayout:
    name: str
    joint_names: tuple[str, ...]
    parents: tuple[int, ...]
    kinematic_chain: tuple[tuple[int, ...], ...]
    # unit direction of each bone in the rest (T-)pose, facing +Z, Y up, left = +X
    raw_offsets: tuple[tuple[float, float, float], ...]
    face_joints: tuple[int, int, int, int]  # r_hip, l_hip, r_shoulder, l_shoulder
    feet_left: tuple[int, int]  # ankle, toe
    feet_right: tuple[int, int]
    feature_dim: int

    @property
    def num_joints(self) -> int:
        return len(self.joint_names)

    def index(self, name: str) -> int:
        return self.joint_names.index(name)

    def mirror_permutation(self) -> list[int]:
        """Joint order after swapping left and right (for mirror augmentation)."""
        perm = []
        for name in self.joint_names:
            if name.startswith("l_"):
                perm.append(self.index("r_" + name[2:]))
            elif name.startswith("r_"):
                perm.append(self.index("l_" + name[2:]))
            else:
                perm.append(self.index(name))
        return perm

    def rest_pose(self, bone_lengths: np.ndarray, directions: tuple | None = None) -> np.ndarray:
        """(J, 3) rest joint positions from per-joint bone lengths (metres), pelvis at origin;
        directions default to the layout's raw offsets (HumanML3D's, arms hanging down)."""
        dirs = np.asarray(directions if directions is not None else self.raw_offsets, dtype=np.float64)
        pose = np.zeros((self.num_joints, 3))
        for j in range(1, self.num_joints):
            pose[j] = pose[self.parents[j]] + dirs[j] * bone_lengths[j]
        return pose

    def bone_lengths(self, joints: np.ndarray) -> np.ndarray:
        """(J,) median length of each joint's bone to its parent over (T, J, 3) joints (root: 0)."""
        out = np.zeros(self.num_joints)
        for j, p in enumerate(self.parents):
            if p >= 0:
                out[j] = float(np.median(np.linalg.norm(joints[:, j] - joints[:, p], axis=-1)))
        return out


SMPL22 = SkeletonLayout(
    name="smpl22",
    joint_names=(
        "pelvis", "l_hip", "r_hip", "spine1", "l_knee", "r_knee", "spine2", "l_ankle", "r_ankle",
        "spine3", "l_foot", "r_foot", "neck", "l_collar", "r_collar", "head", "l_shoulder",
        "r_shoulder", "l_elbow", "r_elbow", "l_wrist", "r_wrist",
    ),
    parents=(-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19),
    kinematic_chain=((0, 2, 5, 8, 11), (0, 1, 4, 7, 10), (0, 3, 6, 9, 12, 15), (9, 14, 17, 19, 21),
                     (9, 13, 16, 18, 20)),
    raw_offsets=(
        (0, 0, 0), (1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, -1, 0), (0, 1, 0), (0, -1, 0),
        (0, -1, 0), (0, 1, 0), (0, 0, 1), (0, 0, 1), (0, 1, 0), (1, 0, 0), (-1, 0, 0), (0, 0, 1),
        (0, -1, 0), (0, -1, 0), (0, -1, 0), (0, -1, 0), (0, -1, 0), (0, -1, 0),
    ),
    face_joints=(2, 1, 17, 16),
    feet_left=(7, 10),
    feet_right=(8, 11),
    feature_dim=263,
)

# A T-pose for skinning and BVH rest offsets: as the raw offsets, but arms out along +-X (the
# character's left is +X when facing +Z), head up, toes forward.
SMPL22_TPOSE = tuple(
    (1, 0, 0) if name in ("l_collar", "l_shoulder", "l_elbow", "l_wrist")
    else (-1, 0, 0) if name in ("r_collar", "r_shoulder", "r_elbow", "r_wrist")
    else (0, 1, 0) if name == "head"
    else off
    for name, off in zip(SMPL22.joint_names, SMPL22.raw_offsets, strict=True)
)

# KIT-ML (Plappert et al.), as laid out by HumanML3D's paramUtil.
KIT21 = SkeletonLayout(
    name="kit21",
    joint_names=(
        "root", "BP", "BT", "BLN", "BUN", "RS", "RE", "RW", "LS", "LE", "LW", "RH", "RK", "RA",
        "RMrot", "RF", "LH", "LK", "LA", "LMrot", "LF",
    ),
    parents=(-1, 0, 1, 2, 3, 3, 5, 6, 3, 8, 9, 0, 11, 12, 13, 14, 0, 16, 17, 18, 19),
    kinematic_chain=((0, 11, 12, 13, 14, 15), (0, 16, 17, 18, 19, 20), (0, 1, 2, 3, 4), (3, 5, 6, 7),
                     (3, 8, 9, 10)),
    raw_offsets=(
        (0, 0, 0), (0, 1, 0), (0, 1, 0), (0, 1, 0), (0, 1, 0), (1, 0, 0), (0, -1, 0), (0, -1, 0),
        (-1, 0, 0), (0, -1, 0), (0, -1, 0), (1, 0, 0), (0, -1, 0), (0, -1, 0), (0, 0, 1), (0, 0, 1),
        (-1, 0, 0), (0, -1, 0), (0, -1, 0), (0, 0, 1), (0, 0, 1),
    ),
    face_joints=(11, 16, 5, 8),
    feet_left=(19, 20),
    feet_right=(14, 15),
    feature_dim=251,
)

LAYOUTS = {"smpl22": SMPL22, "kit21": KIT21}


def layout_for_joints(num_joints: int) -> SkeletonLayout:
    for layout in LAYOUTS.values():
        if layout.num_joints == num_joints:
            return layout
    raise ValueError(f"no skeleton layout has {num_joints} joints (known: 22 SMPL, 21 KIT-ML)")


def layout_for_features(feature_dim: int) -> SkeletonLayout:
    for layout in LAYOUTS.values():
        if layout.feature_dim == feature_dim:
            return layout
    raise ValueError(f"no skeleton layout has {feature_dim}-d features (known: 263 HumanML3D, 251 KIT-ML)")
