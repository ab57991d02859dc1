"""HumanML3D motion features (263-d for 22 joints) and their inverse, in pure numpy.

Layout per frame (Guo et al. 2022), J joints:
  [0]            root yaw velocity (half-angle per frame, radians)
  [1:3]          root x/z velocity in the heading frame (m / frame)
  [3]            root height (m)
  [4 : 4+3(J-1)] joint positions relative to the root, in the heading frame ("ric")
  [.. +6(J-1)]   6-D local joint rotations from inverse kinematics (first two matrix columns)
  [.. +3J]       joint velocities in the heading frame
  [-4:]          foot contacts (left ankle, left toe, right ankle, right toe)

The heading is the body's forward direction (cross(up, across hips + shoulders)), smoothed
over time as HumanML3D does. Unlike HumanML3D's notebook we canonicalise with the *smoothed*
heading, so that the heading at frame 0 is exactly +Z and recover_from_ric reproduces the
canonical joints to float precision. Quaternions here are (w, x, y, z).
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d

from mlct.data.skeleton import SMPL22, SkeletonLayout

HEADING_SMOOTH_FRAMES = 20.0  # HumanML3D's gaussian sigma for the forward direction
FOOT_VELOCITY_THRESHOLD = 0.002  # HumanML3D: squared displacement per frame (m^2) below = contact


# ---------------------------------------------------------------- quaternion helpers (w, x, y, z)
def qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        -1,
    )


def qinv(q: np.ndarray) -> np.ndarray:
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def qrot(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors v (..., 3) by unit quaternions q (..., 4)."""
    qv = q[..., 1:]
    uv = np.cross(qv, v)
    uuv = np.cross(qv, uv)
    return v + 2.0 * (q[..., :1] * uv + uuv)


def qbetween(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Shortest-arc unit quaternion rotating unit vectors u onto v (u != -v)."""
    w = 1.0 + np.sum(u * v, axis=-1, keepdims=True)
    q = np.concatenate([w, np.cross(u, v)], axis=-1)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def quat_wxyz_to_matrix(q: np.ndarray) -> np.ndarray:
    """(..., 4) unit quaternions (w, x, y, z), the convention of every quaternion in this package,
    -> (..., 3, 3) rotation matrices."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def yaw_quat(angle: np.ndarray) -> np.ndarray:
    """Rotation by `angle` radians about +Y."""
    return np.stack([np.cos(angle / 2), np.zeros_like(angle), np.sin(angle / 2), np.zeros_like(angle)], -1)


# ---------------------------------------------------------------- heading and canonical frame
def heading_forward(
    joints: np.ndarray, layout: SkeletonLayout = SMPL22, smooth: float = HEADING_SMOOTH_FRAMES
) -> np.ndarray:
    """(T, 3) unit forward direction on the floor plane, smoothed over time."""
    r_hip, l_hip, r_sh, l_sh = layout.face_joints
    across = (joints[:, r_hip] - joints[:, l_hip]) + (joints[:, r_sh] - joints[:, l_sh])
    across /= np.linalg.norm(across, axis=-1, keepdims=True)
    forward = np.cross(np.array([0.0, 1.0, 0.0]), across)
    if smooth > 0 and len(forward) > 1:
        forward = gaussian_filter1d(forward, smooth, axis=0, mode="nearest")
    forward[:, 1] = 0.0
    return forward / np.linalg.norm(forward, axis=-1, keepdims=True)


def heading_quat(joints: np.ndarray, layout: SkeletonLayout = SMPL22) -> np.ndarray:
    """(T, 4) yaw rotations taking each frame's forward direction onto +Z (HumanML3D's r_rot)."""
    fwd = heading_forward(joints, layout)
    return yaw_quat(-np.arctan2(fwd[:, 0], fwd[:, 2]))


def canonicalize(joints: np.ndarray, layout: SkeletonLayout = SMPL22) -> np.ndarray:
    """Feet on the floor, root at the x/z origin and facing +Z at frame 0 (float64 copy)."""
    j = np.asarray(joints, dtype=np.float64).copy()
    j[..., 1] -= j[..., 1].min()
    j -= j[0, 0] * np.array([1.0, 0.0, 1.0])
    q0 = heading_quat(j, layout)[0]
    return qrot(np.broadcast_to(q0, j.shape[:-1] + (4,)), j)


# ---------------------------------------------------------------- features
def inverse_kinematics(
    joints: np.ndarray, root_quat: np.ndarray, layout: SkeletonLayout = SMPL22
) -> np.ndarray:
    """(T, J, 4) local rotations whose FK with the layout's unit rest offsets points each bone
    at the observed child (HumanML3D's Skeleton.inverse_kinematics_np, one child per joint)."""
    t, n = joints.shape[:2]
    quats = np.zeros((t, n, 4))
    quats[..., 0] = 1.0
    quats[:, 0] = root_quat
    raw = np.asarray(layout.raw_offsets, dtype=np.float64)
    for chain in layout.kinematic_chain:
        r = root_quat
        for parent, child in zip(chain[:-1], chain[1:], strict=True):
            u = np.broadcast_to(raw[child], (t, 3))
            v = joints[:, child] - joints[:, parent]
            v = v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-9)
            local = qmul(qinv(r), qbetween(u, v))
            quats[:, child] = local
            r = qmul(r, local)
    return quats


def foot_contacts(
    joints: np.ndarray, layout: SkeletonLayout = SMPL22, threshold: float = FOOT_VELOCITY_THRESHOLD
) -> tuple[np.ndarray, np.ndarray]:
    def contact(ids: tuple[int, int]) -> np.ndarray:
        disp = joints[1:, list(ids)] - joints[:-1, list(ids)]
        return (np.sum(disp**2, axis=-1) < threshold).astype(np.float64)

    return contact(layout.feet_left), contact(layout.feet_right)


def joints_to_features(joints: np.ndarray, layout: SkeletonLayout = SMPL22) -> np.ndarray:
    """(T, J, 3) canonical joints -> (T-1, F) features (call canonicalize() first)."""
    j = np.asarray(joints, dtype=np.float64)
    if j.ndim != 3 or j.shape[1] != layout.num_joints or j.shape[0] < 2:
        raise ValueError(f"expected (T>=2, {layout.num_joints}, 3) joints, got {j.shape}")
    t, n = j.shape[:2]
    r_rot = heading_quat(j, layout)  # (T, 4) world -> heading frame
    r_rot_j = np.broadcast_to(r_rot[:, None], (t, n, 4))

    # 1. root: yaw velocity (half-angle, as arcsin of the delta quaternion's y in HumanML3D)
    yaw = 2.0 * np.arctan2(r_rot[:, 2], r_rot[:, 0])
    dyaw = np.angle(np.exp(1j * (yaw[1:] - yaw[:-1])))  # wrapped to (-pi, pi]
    r_velocity = dyaw[:, None] / 2.0
    velocity = qrot(r_rot[1:], j[1:, 0] - j[:-1, 0])
    l_velocity = velocity[:, [0, 2]]
    root_y = j[:-1, 0, 1:2]

    # 2. root-relative positions in the heading frame
    ric = j.copy()
    ric[..., 0] -= j[:, :1, 0]
    ric[..., 2] -= j[:, :1, 2]
    ric = qrot(r_rot_j, ric)

    # 3. local rotations (6-D: first two columns of the rotation matrix)
    quats = inverse_kinematics(j, r_rot, layout)
    mats = quat_wxyz_to_matrix(quats)
    cont6d = np.concatenate([mats[..., 0], mats[..., 1]], axis=-1)

    # 4. joint velocities in the heading frame, 5. foot contacts
    local_vel = qrot(r_rot_j[:-1], j[1:] - j[:-1])
    feet_l, feet_r = foot_contacts(j, layout)

    return np.concatenate(
        [
            r_velocity,
            l_velocity,
            root_y,
            ric[:-1, 1:].reshape(t - 1, -1),
            cont6d[:-1, 1:].reshape(t - 1, -1),
            local_vel.reshape(t - 1, -1),
            feet_l,
            feet_r,
        ],
        axis=-1,
    ).astype(np.float32)


def features_to_joints(features: np.ndarray, num_joints: int = 22) -> np.ndarray:
    """HumanML3D's recover_from_ric: (..., T, F) features -> (..., T, J, 3) joint positions."""
    f = np.asarray(features, dtype=np.float64)
    # 1. integrate the yaw velocity (frame 0 has heading identity)
    ang = np.zeros(f.shape[:-1])
    ang[..., 1:] = f[..., :-1, 0]
    ang = np.cumsum(ang, axis=-1)  # half-angles
    cos, sin = np.cos(2 * ang), np.sin(2 * ang)
    # 2. root x/z: rotate heading-frame velocities back to the world (inverse heading) and sum
    vx, vz = np.zeros_like(ang), np.zeros_like(ang)
    vx[..., 1:], vz[..., 1:] = f[..., :-1, 1], f[..., :-1, 2]
    root_x = np.cumsum(cos * vx - sin * vz, axis=-1)
    root_z = np.cumsum(sin * vx + cos * vz, axis=-1)
    # 3. joints: rotate ric positions by the inverse heading, add the root x/z
    ric = f[..., 4 : 4 + (num_joints - 1) * 3].reshape(f.shape[:-1] + (num_joints - 1, 3))
    c, s = cos[..., None], sin[..., None]
    x = c * ric[..., 0] - s * ric[..., 2] + root_x[..., None]
    z = s * ric[..., 0] + c * ric[..., 2] + root_z[..., None]
    body = np.stack([x, ric[..., 1], z], axis=-1)
    root = np.stack([root_x, f[..., 3], root_z], axis=-1)[..., None, :]
    return np.concatenate([root, body], axis=-2).astype(np.float32)


# ---------------------------------------------------------------- normalisation statistics
def feature_groups(num_joints: int) -> list[slice]:
    """Index ranges whose std HumanML3D averages, so no single dimension gets a tiny scale."""
    n = num_joints
    edges = [
        0,
        1,
        3,
        4,
        4 + (n - 1) * 3,
        4 + (n - 1) * 9,
        4 + (n - 1) * 9 + n * 3,
        4 + (n - 1) * 9 + n * 3 + 4,
    ]
    return [slice(a, b) for a, b in zip(edges[:-1], edges[1:], strict=True)]


def mean_std(all_features: np.ndarray, num_joints: int = 22) -> tuple[np.ndarray, np.ndarray]:
    """Per-dimension mean and group-averaged std over (N, F) stacked frames."""
    mean = all_features.mean(axis=0)
    std = all_features.std(axis=0)
    for g in feature_groups(num_joints):
        std[g] = std[g].mean()
    return mean.astype(np.float32), np.maximum(std, 1e-6).astype(np.float32)
