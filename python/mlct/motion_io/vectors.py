"""The export test vector: joints in, the BVH channels and glTF node transforms that the writers
derive from them out. export/mlct_export/make_vectors.py writes it to tests/vectors/motion_export.json; the
browser's exporters replay it (tests/web/export/vectors.test.ts), so that Python and the web page
write the same motion into the same numbers."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from mlct.motion_io.bvh_writer import bvh_euler_degrees, depth_first, end_site, rigid_bvh_text
from mlct.motion_io.glb_writer import node_transforms
from mlct.motion_io.retarget import retarget
from mlct.motion_io.rig import load_rig, rig_dict
from mlct.motion_io.rig_files import rig_bvh_text
from mlct.motion_io.rigid_fit import fit_rigid
from mlct.motion_io.skeleton_fit import fit_skeleton

JOINT_DECIMALS = 6  # the input as the vector stores it: the expected values are computed from exactly these
VALUE_DECIMALS = 7


def _flat(a: np.ndarray, digits: int = VALUE_DECIMALS) -> list[float]:
    return [float(v) for v in np.round(np.asarray(a, dtype=np.float64).ravel(), digits)]


def export_vector(
    joints: np.ndarray,
    fps: float,
    joint_names: Sequence[str],
    parents: Sequence[int],
    rest_pose: np.ndarray,
) -> dict:
    """The vector's fields (JSON-ready); arrays are flat, frame-major, joint order unless named."""
    rounded = np.round(np.asarray(joints, dtype=np.float64), JOINT_DECIMALS)
    fit = fit_skeleton(rounded, joint_names, parents, rest_pose)
    frames, num_joints = rounded.shape[:2]
    order = depth_first(fit.parents)
    channels = np.concatenate([fit.translations, bvh_euler_degrees(fit.local_rotations, "ZXY")], axis=2)
    leaves = [j for j in range(num_joints) if not fit.children(j)]
    nodes = node_transforms(fit)
    return {
        "fps": fps,
        "frames": frames,
        "joint_names": list(joint_names),
        "parents": [int(p) for p in parents],
        "rest_pose": _flat(rest_pose),
        "joints": _flat(rounded, JOINT_DECIMALS),
        "bvh": {
            "order": [list(joint_names)[j] for j in order],
            "offsets": _flat(fit.offsets * (np.arange(num_joints) > 0)[:, None]),
            "end_sites": {joint_names[j]: _flat(end_site(fit.offsets[j])) for j in leaves},
            "channels": "Xposition Yposition Zposition Zrotation Xrotation Yrotation",
            # (frames, J, 6) in file order: each joint's position, then its Z, X, Y rotation in degrees
            "motion": _flat(channels[:, order]),
        },
        "gltf": {
            "rest_translation": _flat(nodes.rest_translation),
            "rest_rotation": _flat(nodes.rest_rotation),
            "translation": _flat(nodes.translation),
            "rotation": _flat(nodes.rotation),
            "inverse_bind": _flat(np.linalg.inv(nodes.world_rest)),  # (J, 4, 4) row-major
        },
    }


def rotation_only_vector(
    joints: np.ndarray, fps: float, joint_names: Sequence[str], parents: Sequence[int], rest_pose: np.ndarray
) -> dict:
    """A cleaned motion and its rotation-only BVH text, which the browser's writer must repeat byte
    for byte and three.js's BVHLoader read back onto the joints."""
    rounded = np.round(np.asarray(joints, dtype=np.float64), JOINT_DECIMALS)
    fit = fit_rigid(rounded, joint_names, parents, rest_pose)
    return {
        "frames": int(rounded.shape[0]),
        "joints": _flat(rounded, JOINT_DECIMALS),
        "text": rigid_bvh_text(fit, list(joint_names), float(fps)),
    }


RIG_VECTOR_FRAMES = 12  # enough frames to turn every bone, few enough to keep the file small


def rig_vector(joints: np.ndarray, fps: float, presets: Sequence[str]) -> dict:
    """A cleaned motion retargeted onto each rig preset: the rig (as its file holds it), the scale,
    the root's positions, every bone's local rotation (x, y, z, w; the rig's axes) and the BVH text,
    which a TypeScript twin of mlct.motion_io.retarget must repeat."""
    rounded = np.round(np.asarray(joints, dtype=np.float64)[:RIG_VECTOR_FRAMES], JOINT_DECIMALS)
    cases = []
    for preset in presets:
        rig = load_rig(preset)
        motion = retarget(rounded, rig)
        quats = Rotation.from_matrix(motion.local_rotations.reshape(-1, 3, 3)).as_quat(canonical=True)
        cases.append(
            {
                "preset": preset,
                "rig": rig_dict(rig),
                "scale": float(motion.scale),
                "root_positions": _flat(motion.root_positions),
                "local_rotations": _flat(quats),  # (frames, bones, 4) in the rig file's bone order
                "bvh": rig_bvh_text(motion, float(fps)),
            }
        )
    return {
        "fps": fps,
        "frames": int(rounded.shape[0]),
        "joints": _flat(rounded, JOINT_DECIMALS),
        "cases": cases,
    }
