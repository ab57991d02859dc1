"""Write joint positions as a Biovision BVH file (hierarchy + per-frame Euler rotations).

Units are the contract's: metres, Y up, facing +Z (Blender's BVH import at scale 1.0 keeps
metres). Rotation channels are intrinsic in the order listed, so "Zrotation Xrotation
Yrotation" means R = Rz @ Rx @ Ry, the convention mlct.bvh reads.
"""

from __future__ import annotations

import io
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

import numpy as np
from scipy.spatial.transform import Rotation

from mlct.motion_io.skeleton_fit import SkeletonFit, fit_skeleton

END_SITE_FRACTION = (
    0.25  # a leaf's end-site bone, as a fraction of its incoming bone (Blender drops 0-length bones)
)
MIN_END_SITE_M = 0.01


def write_bvh(
    path_or_file: str | Path | TextIO,
    joints: np.ndarray,
    fps: float,
    joint_names: Sequence[str],
    parents: Sequence[int],
    rest_pose: np.ndarray | None = None,
    euler_order: str = "ZXY",
) -> None:
    """Write a (T, J, 3) motion in metres as BVH.

    The hierarchy's offsets are the T-pose bone directions (rest_pose, else the skeleton in
    mlct.skeleton with these joint names) times the median bone lengths; the rotations come
    from mlct.motion_io.skeleton_fit.
    """
    if not (isinstance(fps, int | float) and np.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be a positive number, got {fps!r}")
    order = euler_order.upper()
    if sorted(order) != ["X", "Y", "Z"]:
        raise ValueError(f"euler_order must be a permutation of XYZ such as ZXY, got {euler_order!r}")
    fit = fit_skeleton(joints, joint_names, parents, rest_pose)
    text = bvh_text(fit, list(joint_names), float(fps), order)
    if isinstance(path_or_file, str | Path):
        Path(path_or_file).write_text(text, encoding="utf-8")
    else:
        path_or_file.write(text)


def bvh_text(fit: SkeletonFit, joint_names: list[str], fps: float, order: str) -> str:
    out = io.StringIO()
    out.write("HIERARCHY\n")
    _write_joint(out, fit, joint_names, 0, 0, order)
    frames = fit.local_rotations.shape[0]
    out.write(f"MOTION\nFrames: {frames}\nFrame Time: {1.0 / fps:.8f}\n")
    euler = _euler_degrees(fit.local_rotations, order)  # (T, J, 3)
    # MOTION columns follow the hierarchy as written (depth first), not the joint index order
    euler = euler[:, _depth_first(fit, 0)]
    rows = np.concatenate([fit.root_positions, euler.reshape(frames, -1)], axis=1)
    np.savetxt(out, rows, fmt="%.6f")
    return out.getvalue()


def _write_joint(
    out: io.StringIO, fit: SkeletonFit, names: list[str], j: int, depth: int, order: str
) -> None:
    pad = "  " * depth
    rotations = " ".join(f"{axis}rotation" for axis in order)
    if j == 0:
        out.write(f"ROOT {names[j]}\n{pad}{{\n")
        channels = f"6 Xposition Yposition Zposition {rotations}"
    else:
        out.write(f"{pad}JOINT {names[j]}\n{pad}{{\n")
        channels = f"3 {rotations}"
    out.write(f"{pad}  OFFSET {_vec(fit.offsets[j])}\n{pad}  CHANNELS {channels}\n")
    kids = fit.children(j)
    for c in kids:
        _write_joint(out, fit, names, c, depth + 1, order)
    if not kids:
        out.write(f"{pad}  End Site\n{pad}  {{\n{pad}    OFFSET {_vec(_end_site(fit, j))}\n{pad}  }}\n")
    out.write(f"{pad}}}\n")


def _depth_first(fit: SkeletonFit, j: int) -> list[int]:
    return [j] + [k for c in fit.children(j) for k in _depth_first(fit, c)]


def _end_site(fit: SkeletonFit, j: int) -> np.ndarray:
    """Continue a leaf along its incoming bone, so importers draw a bone for it."""
    incoming = fit.offsets[j]
    length = np.linalg.norm(incoming)
    if length == 0.0:
        return np.array([0.0, MIN_END_SITE_M, 0.0])
    return incoming / length * max(END_SITE_FRACTION * length, MIN_END_SITE_M)


def _euler_degrees(rotations: np.ndarray, order: str) -> np.ndarray:
    frames, num_joints = rotations.shape[:2]
    with warnings.catch_warnings():
        # at gimbal lock scipy warns and sets the last angle to 0; the rotation is still exact
        warnings.simplefilter("ignore", UserWarning)
        euler = Rotation.from_matrix(rotations.reshape(-1, 3, 3)).as_euler(order, degrees=True)
    return euler.reshape(frames, num_joints, 3)


def _vec(v: np.ndarray) -> str:
    return " ".join(f"{x:.6f}" for x in v)
