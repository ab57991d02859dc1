"""Motion file formats: BVH, GLB (skinned + animated), HumanML3D .npy and flat JSON."""

from mlct.motion_io.arrays import motion_json, read_npy, write_npy
from mlct.motion_io.bvh_writer import write_bvh
from mlct.motion_io.glb_writer import write_glb
from mlct.motion_io.skeleton_fit import SkeletonFit, fit_skeleton, forward_kinematics

__all__ = [
    "SkeletonFit",
    "fit_skeleton",
    "forward_kinematics",
    "motion_json",
    "read_npy",
    "write_bvh",
    "write_glb",
    "write_npy",
]
