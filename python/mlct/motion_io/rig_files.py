"""A motion retargeted onto a character rig (mlct.motion_io.retarget), as BVH and as GLB.

BVH: the rig's bone names and hierarchy, OFFSETs from its rest pose in its own units and axes (the
root's zero, as in mlct.motion_io.bvh_writer, since readers disagree on adding position channels to
it), position channels on the root alone and rotation channels (ZXY) on every bone, the identity
for the bones no joint drives. GLB: glTF is metres and Y up, so the rig's rest pose is turned and
scaled into that frame (importers turn it back); the skin's joints are the rig's bones, in the bone
frames of mlct.motion_io.glb_writer, and only the root node's translation is animated.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from mlct.motion_io.bvh_writer import _vec, _write_motion, depth_first, end_site, euler_degrees
from mlct.motion_io.glb_writer import node_transforms, skinned_gltf
from mlct.motion_io.retarget import RigMotion
from mlct.motion_io.skeleton_fit import SkeletonFit

ORDER = "ZXY"


def rig_bvh_text(motion: RigMotion, fps: float) -> str:
    rig = motion.rig
    offsets = rig.offsets()
    offsets[0] = 0.0
    out = io.StringIO()
    out.write("HIERARCHY\n")
    rotations = " ".join(f"{axis}rotation" for axis in ORDER)

    def write(b: int, depth: int) -> None:
        pad = "\t" * depth
        channels = (
            f"CHANNELS 6 Xposition Yposition Zposition {rotations}" if b == 0 else f"CHANNELS 3 {rotations}"
        )
        out.write(f"{pad}{'ROOT' if b == 0 else 'JOINT'} {rig.bones[b]}\n{pad}{{\n")
        out.write(f"{pad}\tOFFSET {_vec(offsets[b])}\n{pad}\t{channels}\n")
        kids = rig.children(b)
        for c in kids:
            write(c, depth + 1)
        if not kids:
            incoming = offsets[b] if b else np.array([0.0, 1.0, 0.0])
            out.write(f"{pad}\tEnd Site\n{pad}\t{{\n{pad}\t\tOFFSET {_vec(end_site(incoming))}\n{pad}\t}}\n")
        out.write(f"{pad}}}\n")

    write(0, 0)
    frames = len(motion.root_positions)
    order = depth_first(rig.parents)
    euler = euler_degrees(motion.local_rotations[:, order], ORDER).reshape(frames, -1)
    _write_motion(out, np.concatenate([motion.root_positions, euler], axis=1), fps)
    return out.getvalue()


def write_rig_bvh(path: str | Path, motion: RigMotion, fps: float) -> None:
    Path(path).write_text(rig_bvh_text(motion, float(fps)), encoding="utf-8")


def rig_fit(motion: RigMotion) -> SkeletonFit:
    """The retargeted motion as a SkeletonFit in metres, Y up: fixed offsets below the root."""
    rig = motion.rig
    offsets = rig.offsets() @ rig.axes.T * rig.unit_to_metres
    frames = len(motion.root_positions)
    translations = np.broadcast_to(offsets, (frames, *offsets.shape)).copy()
    translations[:, 0] = motion.root_positions @ rig.axes.T * rig.unit_to_metres
    return SkeletonFit(rig.parents, offsets, motion.rotations_metres(), translations)


def write_rig_glb(path: str | Path, motion: RigMotion, fps: float) -> None:
    fit = rig_fit(motion)
    document = skinned_gltf(
        motion.rig.bones, fit.parents, node_transforms(fit), fit.bind_positions(), float(fps), [0]
    )
    document.save_binary(str(path))
