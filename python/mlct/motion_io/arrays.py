"""Joint arrays on disk: HumanML3D's new_joints .npy layout and a flat JSON form for the web."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import BinaryIO

import numpy as np

from mlct.motion_io.skeleton_fit import validate_motion


def write_npy(path_or_file: str | Path | BinaryIO, joints: np.ndarray) -> None:
    """Save (T, J, 3) positions in metres as float32, the layout of HumanML3D's new_joints/*.npy."""
    arr = np.asarray(joints)
    if arr.ndim != 3 or arr.shape[2] != 3 or arr.shape[0] < 1:
        raise ValueError(f"joints must have shape (frames, joints, 3) with frames >= 1, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError("joints contain NaN or infinite values")
    np.save(path_or_file, arr.astype(np.float32), allow_pickle=False)


def read_npy(path: str | Path, num_joints: int = 22) -> np.ndarray:
    """Load a new_joints-style .npy; raises ValueError unless it is (T, num_joints, 3)."""
    arr = np.load(path, allow_pickle=False)  # never unpickle: the file may come from anywhere
    if arr.ndim != 3 or arr.shape[1:] != (num_joints, 3):
        raise ValueError(f"{Path(path).name}: expected shape (frames, {num_joints}, 3), got {arr.shape}")
    return arr.astype(np.float32)


def motion_json(joints: np.ndarray, fps: float, joint_names: Sequence[str], parents: Sequence[int]) -> str:
    """The contract's JSON form: joints flattened row-major as T*J*3 numbers, plus the skeleton."""
    arr = validate_motion(joints, joint_names, parents).astype(np.float32)
    return json.dumps(
        {
            "fps": fps,
            "frames": int(arr.shape[0]),
            "joint_names": list(joint_names),
            "parents": [int(p) for p in parents],
            "joints": [round(float(v), 6) for v in arr.ravel()],  # micrometres: far below what anyone can see
        }
    )
