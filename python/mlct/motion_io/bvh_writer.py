"""Write joint positions as a Biovision BVH file, in one of two forms.

Rotation-only (rotation_only=True, for cleaned motions, whose bones keep one length): position
channels on the root only, fixed OFFSETs and rotation channels below it, with a branch joint for
each extra child of a joint with several (mlct.motion_io.rigid_fit says why). Every reader takes
this the same way, so three.js, Blender and bvhio reproduce the joints by default.

Per-joint positions (the default, for raw motions, whose bones stretch): every joint has position
and rotation channels.

Units are the contract's: metres, Y up, facing +Z (Blender's BVH import at scale 1.0 keeps metres
and its default axes turn Y up into Blender's Z up). Rotation channels are intrinsic in the order
listed, so "Zrotation Xrotation Yrotation" means R = Rz @ Rx @ Ry, the convention mlct.data.bvh reads.
In the per-joint form, position channels replace the OFFSET (Biovision's convention, Blender's
and mlct.data.bvh's; three.js's BVHLoader adds them instead, see docs/EXPORTS.md): they carry the
generated bone lengths, which change from frame to frame, so the file reproduces the joints exactly.
The OFFSETs are the bind pose, for readers that ignore position channels below the root.
"""

from __future__ import annotations

import io
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

import numpy as np
from scipy.spatial.transform import Rotation

from mlct.motion_io.rigid_fit import RigidFit, branch_name, fit_rigid
from mlct.motion_io.skeleton_fit import SkeletonFit, fit_skeleton

END_SITE_FRACTION = 0.5  # a leaf's end site continues its incoming bone by this fraction of its length
MIN_END_SITE_M = 0.01  # and never less (Blender drops bones shorter than a millimetre)


def write_bvh(
    path_or_file: str | Path | TextIO,
    joints: np.ndarray,
    fps: float,
    joint_names: Sequence[str],
    parents: Sequence[int],
    rest_pose: np.ndarray | None = None,
    euler_order: str = "ZXY",
    rotation_only: bool = False,
) -> None:
    """Write a (T, J, 3) motion in metres as BVH.

    The rotations aim each bone from its rest direction (rest_pose, else the skeleton in
    mlct.data.skeleton with these joint names) at the generated one (mlct.motion_io.skeleton_fit;
    mlct.motion_io.rigid_fit for rotation_only, which refuses bones that change length).
    """
    if not (isinstance(fps, int | float) and np.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be a positive number, got {fps!r}")
    order = euler_order.upper()
    if sorted(order) != ["X", "Y", "Z"]:
        raise ValueError(f"euler_order must be a permutation of XYZ such as ZXY, got {euler_order!r}")
    names = list(joint_names)
    if rotation_only:
        text = rigid_bvh_text(fit_rigid(joints, names, parents, rest_pose), names, float(fps), order)
    else:
        text = bvh_text(fit_skeleton(joints, names, parents, rest_pose), names, float(fps), order)
    if isinstance(path_or_file, str | Path):
        Path(path_or_file).write_text(text, encoding="utf-8")
    else:
        path_or_file.write(text)


def bvh_text(fit: SkeletonFit, joint_names: list[str], fps: float, order: str = "ZXY") -> str:
    out = io.StringIO()
    out.write("HIERARCHY\n")
    _write_joint(out, fit, joint_names, 0, 0, order)
    frames = fit.local_rotations.shape[0]
    rows = np.concatenate([fit.translations, bvh_euler_degrees(fit.local_rotations, order)], axis=2)
    # MOTION columns follow the hierarchy as written (depth first), not the joint index order
    _write_motion(out, rows[:, depth_first(fit.parents)].reshape(frames, -1), fps)
    return out.getvalue()


def _write_motion(out: io.StringIO, rows: np.ndarray, fps: float) -> None:
    """The MOTION section: one row of channel values (frames, channels) per frame."""
    out.write(f"MOTION\nFrames: {rows.shape[0]}\nFrame Time: {1.0 / fps:.8f}\n")
    rows = rows.copy()
    rows[np.abs(rows) < 5e-7] = 0.0  # no "-0.000000"
    np.savetxt(out, rows, fmt="%.6f")


def _write_joint(
    out: io.StringIO, fit: SkeletonFit, names: list[str], j: int, depth: int, order: str
) -> None:
    pad = "\t" * depth
    rotations = " ".join(f"{axis}rotation" for axis in order)
    # the root's OFFSET is zero: its position channels hold its world position either way
    offset = np.zeros(3) if j == 0 else fit.offsets[j]
    out.write(f"{pad}{'ROOT' if j == 0 else 'JOINT'} {names[j]}\n{pad}{{\n")
    out.write(f"{pad}\tOFFSET {_vec(offset)}\n{pad}\tCHANNELS 6 Xposition Yposition Zposition {rotations}\n")
    kids = fit.children(j)
    for c in kids:
        _write_joint(out, fit, names, c, depth + 1, order)
    if not kids:
        _write_end_site(out, pad, fit.offsets[j])
    out.write(f"{pad}}}\n")


def _write_end_site(out: io.StringIO, pad: str, incoming: np.ndarray) -> None:
    out.write(f"{pad}\tEnd Site\n{pad}\t{{\n{pad}\t\tOFFSET {_vec(end_site(incoming))}\n{pad}\t}}\n")


def rigid_bvh_text(fit: RigidFit, joint_names: list[str], fps: float, order: str = "ZXY") -> str:
    """The rotation-only form: root position and rotation, then one rotation per joint in file order."""
    out = io.StringIO()
    out.write("HIERARCHY\n")
    _write_rigid_joint(out, fit, joint_names, 0, 0, order)
    frames = fit.local_rotations.shape[0]
    rotations = [
        fit.branch_rotations[j] if branch else fit.local_rotations[:, j] for j, branch in rigid_order(fit)
    ]
    euler = euler_degrees(np.stack(rotations, axis=1), order)
    _write_motion(out, np.concatenate([fit.root_positions, euler.reshape(frames, -1)], axis=1), fps)
    return out.getvalue()


def rigid_order(fit: RigidFit, j: int = 0) -> list[tuple[int, bool]]:
    """(joint, is its branch joint) in the order the rotation-only file lists them: depth first,
    a branch joint just before the joint it carries."""
    out = [(j, False)]
    for c in fit.children(j):
        out += ([(c, True)] if fit.has_branch(c) else []) + rigid_order(fit, c)
    return out


def _write_rigid_joint(
    out: io.StringIO, fit: RigidFit, names: list[str], j: int, depth: int, order: str
) -> None:
    pad = "\t" * depth
    rotations = " ".join(f"{axis}rotation" for axis in order)
    positions = "Xposition Yposition Zposition " if j == 0 else ""
    channels = f"CHANNELS {6 if j == 0 else 3} {positions}{rotations}"
    out.write(f"{pad}{'ROOT' if j == 0 else 'JOINT'} {names[j]}\n{pad}{{\n")
    out.write(f"{pad}\tOFFSET {_vec(fit.offsets[j])}\n{pad}\t{channels}\n")
    kids = fit.children(j)
    for c in kids:
        if not fit.has_branch(c):
            _write_rigid_joint(out, fit, names, c, depth + 1, order)
            continue
        inner = pad + "\t"  # the branch joint sits on j (OFFSET zero) and carries c
        out.write(f"{inner}JOINT {branch_name(names[j], names[c])}\n{inner}{{\n")
        out.write(f"{inner}\tOFFSET {_vec(np.zeros(3))}\n{inner}\tCHANNELS 3 {rotations}\n")
        _write_rigid_joint(out, fit, names, c, depth + 2, order)
        out.write(f"{inner}}}\n")
    if not kids:
        _write_end_site(out, pad, fit.offsets[j])
    out.write(f"{pad}}}\n")


def depth_first(parents: Sequence[int], j: int = 0) -> list[int]:
    """Joints in the order BVH lists them: depth first from `j`, children in joint order."""
    return [j] + [k for c, p in enumerate(parents) if p == j for k in depth_first(parents, c)]


def end_site(incoming: np.ndarray) -> np.ndarray:
    """A leaf's End Site: continues its incoming bone, so importers draw a bone for it."""
    length = np.linalg.norm(incoming)
    if length < 1e-6:
        return np.array([0.0, MIN_END_SITE_M, 0.0])
    return incoming / length * max(END_SITE_FRACTION * length, MIN_END_SITE_M)


def bvh_euler_degrees(rotations: np.ndarray, order: str = "ZXY") -> np.ndarray:
    """(T, J, 3) intrinsic Euler angles in degrees, in the order the channels list them."""
    frames, num_joints = rotations.shape[:2]
    with warnings.catch_warnings():
        # at gimbal lock scipy warns and sets the last angle to 0; the rotation is still exact
        warnings.simplefilter("ignore", UserWarning)
        euler = Rotation.from_matrix(rotations.reshape(-1, 3, 3)).as_euler(order, degrees=True)
    return euler.reshape(frames, num_joints, 3)


# |sin x| at or above this is gimbal lock for ZXY: Y is set to zero and Z takes the whole turn.
# So close to 1 that the rotation written differs from the solved one by micrometres at most
# (three.js's Euler uses 0.9999999, which can be off by a millimetre just short of the lock).
GIMBAL_LOCK = 1.0 - 1e-12


def euler_degrees(rotations: np.ndarray, order: str = "ZXY") -> np.ndarray:
    """bvh_euler_degrees, but for ZXY a closed form from the matrix that the browser repeats
    (web/src/export/rigidBones.ts: eulerZXY), so both write the rotation-only file byte for byte."""
    if order != "ZXY":
        return bvh_euler_degrees(rotations, order)
    m = rotations
    x = np.arcsin(np.clip(m[..., 2, 1], -1.0, 1.0))
    free = np.abs(m[..., 2, 1]) < GIMBAL_LOCK
    y = np.where(free, np.arctan2(-m[..., 2, 0], m[..., 2, 2]), 0.0)
    z = np.where(free, np.arctan2(-m[..., 0, 1], m[..., 1, 1]), np.arctan2(m[..., 1, 0], m[..., 0, 0]))
    return np.degrees(np.stack([z, x, y], axis=-1))


def _vec(v: np.ndarray) -> str:
    return " ".join(f"{0.0 if abs(x) < 5e-7 else x:.6f}" for x in v)
