"""Write joint positions as a binary glTF 2.0 (GLB): a skinned stick figure and its animation.

One node per joint (node index = joint index), a skin over them, a mesh of one box per bone
plus a small cube per joint (each box weighted 1.0 to one joint, so no blending is needed),
and one animation with a rotation and a translation channel on every joint node: the
translations carry the generated bone lengths, which change from frame to frame, so the file
reproduces the joints exactly. In the rest pose each node's +Y axis points along its bone
(mlct.motion_io.skeleton_fit.bone_frames), the bone axis of Blender's glTF importer, so its
default import shows each bone pointing at its child. The browser's exportGLB writes the same
node transforms (tests/vectors/motion_export.json). glTF is Y up, metres, +Z forward: the
contract's frame, so no axis swap. Spec: https://registry.khronos.org/glTF/specs/2.0/glTF-2.0.html
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pygltflib as gltf
from scipy.spatial.transform import Rotation

from mlct.motion_io.skeleton_fit import SkeletonFit, bone_directions, bone_frames, fit_skeleton

BONE_WIDTH_M = 0.035
BONE_WIDTH_FRACTION = 0.3  # short bones (collars, feet) get thinner boxes
JOINT_CUBE_M = 0.045
BODY_COLOUR = [0.86, 0.55, 0.24, 1.0]  # linear RGBA
GLB_ALIGNMENT = 4  # every bufferView offset a multiple of 4 bytes (spec 3.6.2.4)


class _BufferBuilder:
    """Packs arrays into one binary buffer and records a bufferView + accessor for each."""

    def __init__(self) -> None:
        self.chunks: list[bytes] = []
        self.offset = 0
        self.views: list[gltf.BufferView] = []
        self.accessors: list[gltf.Accessor] = []

    def add(
        self, array: np.ndarray, accessor_type: str, target: int | None = None, with_bounds: bool = False
    ) -> int:
        data = np.ascontiguousarray(array)
        component = {np.dtype(np.float32): gltf.FLOAT, np.dtype(np.uint16): gltf.UNSIGNED_SHORT}[data.dtype]
        raw = data.tobytes()
        self.views.append(
            gltf.BufferView(buffer=0, byteOffset=self.offset, byteLength=len(raw), target=target)
        )
        rows = data.reshape(data.shape[0], -1)
        accessor = gltf.Accessor(
            bufferView=len(self.views) - 1, componentType=component, count=rows.shape[0], type=accessor_type
        )
        if with_bounds:  # required for POSITION and animation inputs
            accessor.min = rows.min(axis=0).tolist()
            accessor.max = rows.max(axis=0).tolist()
        self.accessors.append(accessor)
        padding = (-len(raw)) % GLB_ALIGNMENT
        self.chunks.append(raw + b"\x00" * padding)
        self.offset += len(raw) + padding
        return len(self.accessors) - 1

    def blob(self) -> bytes:
        return b"".join(self.chunks)


def write_glb(
    path: str | Path,
    joints: np.ndarray,
    fps: float,
    joint_names: Sequence[str],
    parents: Sequence[int],
    rest_pose: np.ndarray | None = None,
) -> None:
    """Write a (T, J, 3) motion in metres as an animated, skinned GLB file."""
    if not (isinstance(fps, int | float) and np.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be a positive number, got {fps!r}")
    fit = fit_skeleton(joints, joint_names, parents, rest_pose)
    document = build_gltf(fit, list(joint_names), float(fps))
    document.save_binary(str(path))


@dataclass(frozen=True)
class NodeTransforms:
    """The joint nodes' glTF transforms: rest (J, ...) and per frame (T, J, ...).

    Rotations are unit quaternions (x, y, z, w), the per-frame ones sign-continuous over time.
    world_rest: (J, 4, 4) the nodes' rest world matrices, whose inverses are the skin's
    inverse bind matrices.
    """

    rest_translation: np.ndarray
    rest_rotation: np.ndarray
    translation: np.ndarray
    rotation: np.ndarray
    world_rest: np.ndarray


def node_transforms(fit: SkeletonFit) -> NodeTransforms:
    """Re-express the fit in nodes whose rest frames are the bone frames C_j.

    A joint's world transform becomes W_j C_j, so its local one is C_p^T L_j C_j with
    translation C_p^T t_j (C of the root's parent: the identity); world joint positions do not change.
    """
    bind = fit.bind_positions()
    frames_c = bone_frames(bone_directions(fit.parents, bind))  # (J, 3, 3)
    parent_c = np.stack([frames_c[p] if p >= 0 else np.eye(3) for p in fit.parents])
    parent_inv = parent_c.transpose(0, 2, 1)
    rest_rot = parent_inv @ frames_c
    rest_trans = np.einsum("jab,jb->ja", parent_inv, fit.offsets)
    rotation = parent_inv[None] @ fit.local_rotations @ frames_c[None]
    translation = np.einsum("jab,tjb->tja", parent_inv, fit.translations)
    world = np.tile(np.eye(4), (len(fit.parents), 1, 1))
    world[:, :3, :3] = frames_c
    world[:, :3, 3] = bind
    frames, num_joints = rotation.shape[:2]
    quats = Rotation.from_matrix(rotation.reshape(-1, 3, 3)).as_quat().reshape(frames, num_joints, 4)
    return NodeTransforms(
        rest_translation=rest_trans,
        rest_rotation=_canonical(Rotation.from_matrix(rest_rot).as_quat()),
        translation=translation,
        rotation=np.stack([_continuous(_canonical(quats[:, j])) for j in range(num_joints)], axis=1),
        world_rest=world,
    )


def build_gltf(fit: SkeletonFit, joint_names: list[str], fps: float) -> gltf.GLTF2:
    return skinned_gltf(
        joint_names, fit.parents, node_transforms(fit), fit.bind_positions(), fps, range(len(joint_names))
    )


def skinned_gltf(
    joint_names: Sequence[str],
    parents: Sequence[int],
    transforms: NodeTransforms,
    bind: np.ndarray,
    fps: float,
    translated: Sequence[int],
) -> gltf.GLTF2:
    """The document: joint nodes, their skin, a stick figure in the bind pose (bind: (J, 3) world
    joint positions), and an animation of every node's rotation and of the `translated` nodes'
    translations (all of them for our skeleton, the root alone for a character rig)."""
    num_joints = len(joint_names)
    buffers = _BufferBuilder()
    children = [[c for c, p in enumerate(parents) if p == j] for j in range(num_joints)]

    # 1. joint nodes in the bind pose, each turned so that its +Y axis runs along its bone
    nodes = [
        gltf.Node(
            name=joint_names[j],
            translation=[float(v) for v in transforms.rest_translation[j]],
            rotation=[float(v) for v in transforms.rest_rotation[j]],
            children=children[j],
        )
        for j in range(num_joints)
    ]

    # 2. skin: inverse bind matrices invert the nodes' rest world matrices
    inverse_bind = np.linalg.inv(transforms.world_rest).astype(np.float32)
    inverse_bind[:, 3] = (0.0, 0.0, 0.0, 1.0)  # exactly affine, as the spec requires
    ibm = buffers.add(inverse_bind.transpose(0, 2, 1).copy(), "MAT4")  # glTF matrices are column-major
    skin = gltf.Skin(name="skeleton", joints=list(range(num_joints)), skeleton=0, inverseBindMatrices=ibm)

    # 3. mesh in bind-pose world coordinates
    positions, normals, joint_ids, indices = _stick_figure(parents, bind.astype(np.float32))
    weights = np.zeros((len(positions), 4), dtype=np.float32)
    weights[:, 0] = 1.0
    attributes = gltf.Attributes(
        POSITION=buffers.add(positions, "VEC3", gltf.ARRAY_BUFFER, with_bounds=True),
        NORMAL=buffers.add(normals, "VEC3", gltf.ARRAY_BUFFER),
        JOINTS_0=buffers.add(joint_ids, "VEC4", gltf.ARRAY_BUFFER),
        WEIGHTS_0=buffers.add(weights, "VEC4", gltf.ARRAY_BUFFER),
    )
    primitive = gltf.Primitive(
        attributes=attributes, material=0, indices=buffers.add(indices, "SCALAR", gltf.ELEMENT_ARRAY_BUFFER)
    )
    mesh_node = len(nodes)
    nodes.append(gltf.Node(name="body", mesh=0, skin=0))  # skinned meshes ignore their node's transform

    # 4. animation
    animation = _animation(transforms, fps, buffers, set(translated))

    blob = buffers.blob()
    document = gltf.GLTF2(
        asset=gltf.Asset(generator="mlct.motion_io", version="2.0"),
        scene=0,
        scenes=[gltf.Scene(nodes=[0, mesh_node])],
        nodes=nodes,
        skins=[skin],
        meshes=[gltf.Mesh(name="body", primitives=[primitive])],
        materials=[
            gltf.Material(
                name="body",
                pbrMetallicRoughness=gltf.PbrMetallicRoughness(
                    baseColorFactor=BODY_COLOUR, metallicFactor=0.0, roughnessFactor=0.6
                ),
            )
        ],
        animations=[animation],
        accessors=buffers.accessors,
        bufferViews=buffers.views,
        buffers=[gltf.Buffer(byteLength=len(blob))],
    )
    document.set_binary_blob(blob)
    return document


def _animation(
    transforms: NodeTransforms, fps: float, buffers: _BufferBuilder, translated: set[int]
) -> gltf.Animation:
    frames, num_joints = transforms.rotation.shape[:2]
    times = (np.arange(frames) / fps).astype(np.float32)
    time_accessor = buffers.add(times, "SCALAR", with_bounds=True)
    samplers, channels = [], []
    for j in range(num_joints):
        moves = [("translation", transforms.translation[:, j], "VEC3")] if j in translated else []
        for path, values, kind in [*moves, ("rotation", transforms.rotation[:, j], "VEC4")]:
            output = buffers.add(values.astype(np.float32), kind)
            samplers.append(
                gltf.AnimationSampler(input=time_accessor, output=output, interpolation=gltf.ANIM_LINEAR)
            )
            channels.append(
                gltf.AnimationChannel(
                    sampler=len(samplers) - 1, target=gltf.AnimationChannelTarget(node=j, path=path)
                )
            )
    return gltf.Animation(name="motion", samplers=samplers, channels=channels)


def _canonical(quats: np.ndarray) -> np.ndarray:
    """Unit quaternions with w >= 0 (q and -q are one rotation)."""
    quats = quats / np.linalg.norm(quats, axis=-1, keepdims=True)
    return np.where(quats[..., 3:] < 0, -quats, quats)


def _continuous(quats: np.ndarray) -> np.ndarray:
    """Flip signs so consecutive quaternions lie in one hemisphere (slerp then takes the short way)."""
    out = quats.copy()
    for t in range(1, len(out)):
        if np.dot(out[t], out[t - 1]) < 0:
            out[t] = -out[t]
    return out


def _stick_figure(
    parents: Sequence[int], bind: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Boxes along each bone (moved by the parent joint) and a cube at each joint."""
    boxes = []
    for j in range(1, len(parents)):
        p = parents[j]
        length = float(np.linalg.norm(bind[j] - bind[p]))
        width = min(BONE_WIDTH_M, BONE_WIDTH_FRACTION * length)
        boxes.append((bind[p], bind[j], width, p))
    for j in range(len(parents)):
        half = np.array([0.0, JOINT_CUBE_M / 2, 0.0], dtype=np.float32)
        boxes.append((bind[j] - half, bind[j] + half, JOINT_CUBE_M, j))
    parts = [_box(start, end, width) for start, end, width, _ in boxes]
    positions = np.concatenate([p for p, _ in parts]).astype(np.float32)
    normals = np.concatenate([n for _, n in parts]).astype(np.float32)
    joint_ids = np.zeros((len(positions), 4), dtype=np.uint16)
    joint_ids[:, 0] = np.repeat([joint for *_, joint in boxes], 24)
    indices = np.concatenate([_BOX_INDICES + 24 * k for k in range(len(boxes))]).astype(np.uint16)
    return positions, normals, joint_ids, indices


# a unit cube as 6 faces x 4 corners (flat normals need their own vertices), counter-clockwise outside
_FACES = [  # (normal axis, sign)
    (0, 1),
    (0, -1),
    (1, 1),
    (1, -1),
    (2, 1),
    (2, -1),
]
_BOX_INDICES = np.concatenate([np.array([0, 1, 2, 0, 2, 3]) + 4 * f for f in range(6)])


def _box(start: np.ndarray, end: np.ndarray, width: float) -> tuple[np.ndarray, np.ndarray]:
    """(24, 3) corners and normals of a box of square cross-section `width` from start to end."""
    axis = end - start
    length = float(np.linalg.norm(axis))
    along = axis / length if length > 0 else np.array([0.0, 1.0, 0.0])
    helper = np.array([1.0, 0.0, 0.0]) if abs(along[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
    side = np.cross(along, helper)
    side /= np.linalg.norm(side)
    frame = np.stack(
        [side * width / 2, along * length / 2, np.cross(side, along) * width / 2]
    )  # half-extents
    centre = (start + end) / 2
    corners, normals = [], []
    for axis_id, sign in _FACES:
        u, v = [a for a in range(3) if a != axis_id]
        square = [(-1, -1), (1, -1), (1, 1), (-1, 1)]
        if (sign > 0) != ((u, v, axis_id) in ((0, 1, 2), (1, 2, 0), (2, 0, 1))):
            square = square[::-1]  # keep the winding counter-clockwise seen from outside
        for a, b in square:
            local = np.zeros(3)
            local[axis_id], local[u], local[v] = sign, a, b
            corners.append(centre + local @ frame)
        normal = np.zeros(3)
        normal[axis_id] = sign
        direction = normal @ frame
        normals.extend([direction / np.linalg.norm(direction)] * 4)
    return np.array(corners), np.array(normals)
