"""Our BVH as a third reader sees it: bvhio (PyPI), with its default settings, beside
mlct.data.bvh (tests/python/test_motion_io.py), three.js's BVHLoader (tests/web/export) and Blender
(tests/blender)."""

from __future__ import annotations

from pathlib import Path

import bvhio
import numpy as np
import pytest
from test_motion_io import NAMES, PARENTS, rigid_motion, stretching_motion

from mlct.data.skeleton import FPS
from mlct.inference.cleanup import cleanup
from mlct.motion_io import write_bvh

MM = 1e-3


def bvhio_joints(path: Path, frames: int) -> np.ndarray:
    """(T, 22, 3) world positions of our 22 joints as bvhio poses them; branch joints are skipped."""
    root = bvhio.readAsHierarchy(str(path))
    by_name = {joint.Name: joint for joint, *_ in root.layout()}
    out = np.empty((frames, len(NAMES), 3))
    for f in range(frames):
        root.loadPose(f, recursive=True)
        out[f] = [tuple(by_name[n].PositionWorld) for n in NAMES]
    return out


@pytest.mark.parametrize("motion", ["cleaned stretching", "cleaned rigid"])
def test_bvhio_reads_the_rotation_only_file_exactly(tmp_path: Path, motion: str) -> None:
    source = stretching_motion(frames=30) if motion == "cleaned stretching" else rigid_motion(frames=30)
    joints = cleanup(source.astype(np.float64))
    path = tmp_path / "cleaned.bvh"
    write_bvh(path, joints, FPS, NAMES, PARENTS, rotation_only=True)
    # bvhio computes in float32: micrometres
    assert np.linalg.norm(bvhio_joints(path, len(joints)) - joints, axis=-1).max() < 0.01 * MM


def test_bvhio_takes_per_joint_positions_as_biovision_does(tmp_path: Path) -> None:
    """A raw motion's stretching bones ride on position channels, which bvhio (as Blender) takes as
    the joint's whole translation."""
    joints = stretching_motion(frames=30)
    path = tmp_path / "raw.bvh"
    write_bvh(path, joints, FPS, NAMES, PARENTS)
    assert np.linalg.norm(bvhio_joints(path, len(joints)) - joints, axis=-1).max() < 0.01 * MM
