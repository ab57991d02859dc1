"""BVH reading: hierarchy and motion parsing, forward kinematics, resampling, retargeting.

Conventions: rotation channels are applied in the order listed (intrinsic), so
"Zrotation Xrotation Yrotation" means R = Rz @ Rx @ Ry. A joint's position channels
replace the matching axes of its OFFSET (the Biovision convention, and what the Bandai files
use: their position channels repeat the offsets).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from mlct.skeleton import SMPL22, SkeletonLayout

SKELETON_DIR = Path(__file__).with_name("skeletons")
_AXES = {"X": 0, "Y": 1, "Z": 2}


class BVHError(ValueError):
    """A BVH file that cannot be used; the message says why in one line."""


@dataclass
class BVHJoint:
    name: str
    parent: int
    offset: np.ndarray  # (3,) source units
    channels: list[str] = field(default_factory=list)
    channel_start: int = 0


@dataclass
class BVHClip:
    joints: list[BVHJoint]
    frame_time: float  # seconds
    motion: np.ndarray  # (frames, channels)

    @property
    def num_frames(self) -> int:
        return self.motion.shape[0]

    @property
    def fps(self) -> float:
        return 1.0 / self.frame_time

    def index(self, name: str) -> int:
        for i, j in enumerate(self.joints):
            if j.name == name:
                return i
        raise KeyError(name)


def parse_bvh(text: str) -> BVHClip:
    """Parse BVH text; raises BVHError with a one-line reason."""
    head, sep, motion_text = text.partition("MOTION")
    if not sep:
        raise BVHError("no MOTION section")
    tokens = head.split()
    if not tokens or tokens[0] != "HIERARCHY":
        raise BVHError("does not start with HIERARCHY")
    joints: list[BVHJoint] = []
    stack: list[int] = []
    n_channels = 0
    i = 1
    pending_end_site = False
    try:
        while i < len(tokens):
            tok = tokens[i]
            if tok in ("ROOT", "JOINT"):
                parent = stack[-1] if stack else -1
                if tok == "ROOT" and joints:
                    raise BVHError("more than one ROOT")
                joints.append(BVHJoint(name=tokens[i + 1], parent=parent, offset=np.zeros(3)))
                i += 2
            elif tok == "End":
                pending_end_site = True
                i += 2  # "End Site"
            elif tok == "{":
                stack.append(-2 if pending_end_site else len(joints) - 1)
                pending_end_site = False
                i += 1
            elif tok == "}":
                stack.pop()
                i += 1
            elif tok == "OFFSET":
                off = np.array([float(v) for v in tokens[i + 1 : i + 4]])
                if stack and stack[-1] >= 0:
                    joints[stack[-1]].offset = off
                i += 4
            elif tok == "CHANNELS":
                count = int(tokens[i + 1])
                names = tokens[i + 2 : i + 2 + count]
                if len(names) != count or any(n[1:] not in ("position", "rotation") for n in names):
                    raise BVHError(f"bad CHANNELS line for joint {joints[-1].name}")
                joints[-1].channels = names
                joints[-1].channel_start = n_channels
                n_channels += count
                i += 2 + count
            else:
                raise BVHError(f"unexpected token {tok!r} in HIERARCHY")
    except (IndexError, ValueError) as e:
        if isinstance(e, BVHError):
            raise
        raise BVHError(f"malformed HIERARCHY ({e})") from None
    if stack:
        raise BVHError("unbalanced braces in HIERARCHY")
    if not joints:
        raise BVHError("no joints")

    lines = motion_text.strip().splitlines()
    if len(lines) < 2 or not lines[0].startswith("Frames:") or not lines[1].startswith("Frame Time:"):
        raise BVHError("MOTION section lacks 'Frames:' / 'Frame Time:'")
    try:
        n_frames = int(lines[0].split(":")[1])
        frame_time = float(lines[1].split(":")[1])
    except ValueError:
        raise BVHError("unreadable frame count or frame time") from None
    if n_frames <= 0:
        raise BVHError("zero-length clip (Frames: 0)")
    if not np.isfinite(frame_time) or frame_time <= 0:
        raise BVHError(f"bad frame time {frame_time}")
    rows = [ln for ln in lines[2:] if ln.strip()]
    if len(rows) < n_frames:
        raise BVHError(f"truncated: header says {n_frames} frames, file has {len(rows)}")
    try:
        values = np.array(" ".join(rows[:n_frames]).split(), dtype=np.float64)
    except ValueError:
        raise BVHError("non-numeric value in MOTION data") from None
    if values.size != n_frames * n_channels:
        bad = next((k for k, r in enumerate(rows[:n_frames]) if len(r.split()) != n_channels), -1)
        raise BVHError(f"wrong channel count: expected {n_channels} values per frame (first bad frame {bad})")
    motion = values.reshape(n_frames, n_channels)
    if not np.all(np.isfinite(motion)):
        raise BVHError("NaN or infinite values in MOTION data")
    return BVHClip(joints=joints, frame_time=frame_time, motion=motion)


def read_bvh(path: str | Path) -> BVHClip:
    try:
        text = Path(path).read_text(encoding="utf-8", errors="strict")
    except UnicodeDecodeError:
        raise BVHError("not a text file") from None
    return parse_bvh(text)


def local_transforms(clip: BVHClip) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame local rotations (F, J, 4) as scipy quaternions (x, y, z, w) and translations (F, J, 3)."""
    f = clip.num_frames
    quats = np.zeros((f, len(clip.joints), 4))
    trans = np.zeros((f, len(clip.joints), 3))
    for j, joint in enumerate(clip.joints):
        trans[:, j] = joint.offset
        rot_axes, rot_cols = "", []
        for k, ch in enumerate(joint.channels):
            col = clip.motion[:, joint.channel_start + k]
            if ch.endswith("position"):
                trans[:, j, _AXES[ch[0].upper()]] = col
            else:
                rot_axes += ch[0].upper()
                rot_cols.append(col)
        if rot_axes:
            quats[:, j] = Rotation.from_euler(rot_axes, np.stack(rot_cols, -1), degrees=True).as_quat()
        else:
            quats[:, j] = (0.0, 0.0, 0.0, 1.0)
    return quats, trans


def resample(
    quats: np.ndarray, trans: np.ndarray, src_fps: float, dst_fps: float
) -> tuple[np.ndarray, np.ndarray]:
    """Resample local transforms: slerp for rotations, linear for translations."""
    f = quats.shape[0]
    src_t = np.arange(f) / src_fps
    n_dst = int(np.floor(src_t[-1] * dst_fps + 1e-9)) + 1
    dst_t = np.arange(n_dst) / dst_fps
    if f == 1:
        return quats[:1].copy(), trans[:1].copy()
    out_q = np.empty((n_dst, quats.shape[1], 4))
    for j in range(quats.shape[1]):
        out_q[:, j] = Slerp(src_t, Rotation.from_quat(quats[:, j]))(dst_t).as_quat()
    out_t = np.empty((n_dst, *trans.shape[1:]))
    for j in range(trans.shape[1]):
        for a in range(3):
            out_t[:, j, a] = np.interp(dst_t, src_t, trans[:, j, a])
    return out_q, out_t


def forward_kinematics(parents: list[int], quats: np.ndarray, trans: np.ndarray) -> np.ndarray:
    """Global joint positions (F, J, 3) from local rotations (x, y, z, w) and translations."""
    f, n = quats.shape[:2]
    local_r = Rotation.from_quat(quats.reshape(-1, 4)).as_matrix().reshape(f, n, 3, 3)
    glob_r = np.empty_like(local_r)
    pos = np.empty((f, n, 3))
    for j, p in enumerate(parents):
        if p < 0:
            glob_r[:, j] = local_r[:, j]
            pos[:, j] = trans[:, j]
        else:
            glob_r[:, j] = glob_r[:, p] @ local_r[:, j]
            pos[:, j] = np.einsum("fab,fb->fa", glob_r[:, p], trans[:, j]) + pos[:, p]
    return pos


@dataclass(frozen=True)
class SkeletonMap:
    """How one source skeleton maps onto a target layout: data, not code (skeletons/*.json)."""

    name: str
    unit_to_metres: float
    up_axis: str
    joints: dict[str, str | dict]

    @classmethod
    def load(cls, name_or_path: str | Path) -> SkeletonMap:
        path = Path(name_or_path)
        if not path.suffix:
            path = SKELETON_DIR / f"{name_or_path}.json"
        d = json.loads(path.read_text())
        return cls(
            name=d["name"],
            unit_to_metres=float(d["unit_to_metres"]),
            up_axis=d["up_axis"],
            joints=d["joints"],
        )

    def source_names(self) -> set[str]:
        names: set[str] = set()
        for spec in self.joints.values():
            names.update([spec] if isinstance(spec, str) else spec["lerp"][:2])
        return names

    def matches(self, clip: BVHClip) -> bool:
        have = {j.name for j in clip.joints}
        return self.source_names() <= have


def available_maps() -> list[SkeletonMap]:
    return [SkeletonMap.load(p) for p in sorted(SKELETON_DIR.glob("*.json"))]


def detect_map(clip: BVHClip, maps: list[SkeletonMap] | None = None) -> SkeletonMap:
    for m in maps or available_maps():
        if m.matches(clip):
            return m
    names = ", ".join(j.name for j in clip.joints[:6])
    raise BVHError(f"unknown skeleton (joints {names}, ...): add a mapping file under {SKELETON_DIR}")


def retarget(
    clip: BVHClip, positions: np.ndarray, smap: SkeletonMap, layout: SkeletonLayout = SMPL22
) -> np.ndarray:
    """Map source global positions (F, Jsrc, 3) onto the layout's joints, in metres, Y up."""
    out = np.empty((positions.shape[0], layout.num_joints, 3))
    for j, name in enumerate(layout.joint_names):
        spec = smap.joints.get(name)
        if spec is None:
            raise BVHError(f"mapping {smap.name} lacks target joint {name}")
        if isinstance(spec, str):
            out[:, j] = positions[:, clip.index(spec)]
        else:
            a, b, w = spec["lerp"]
            out[:, j] = (1 - w) * positions[:, clip.index(a)] + w * positions[:, clip.index(b)]
    out *= smap.unit_to_metres
    if smap.up_axis.lower() == "z":  # Z-up right-handed -> Y-up: (x, y, z) -> (x, z, -y)
        out = np.stack([out[..., 0], out[..., 2], -out[..., 1]], axis=-1)
    elif smap.up_axis.lower() != "y":
        raise BVHError(f"mapping {smap.name}: unsupported up axis {smap.up_axis}")
    return out


def bvh_to_joints(
    path: str | Path, fps: float = 20.0, smap: SkeletonMap | None = None, layout: SkeletonLayout = SMPL22
) -> np.ndarray:
    """Read a BVH file and return (F, J, 3) joint positions in metres, Y up, resampled to `fps`."""
    clip = read_bvh(path)
    smap = smap or detect_map(clip)
    quats, trans = local_transforms(clip)
    quats, trans = resample(quats, trans, clip.fps, fps)
    parents = [j.parent for j in clip.joints]
    joints = retarget(clip, forward_kinematics(parents, quats, trans), smap, layout)
    if not np.all(np.isfinite(joints)):
        raise BVHError("non-finite joint positions after forward kinematics")
    return joints.astype(np.float32)


def read_bvh_positions(path: str | Path) -> tuple[np.ndarray, list[str], float]:
    """Global positions of every BVH joint at the file's own rate: (F, J, 3) source units, names, fps."""
    clip = read_bvh(path)
    quats, trans = local_transforms(clip)
    pos = forward_kinematics([j.parent for j in clip.joints], quats, trans)
    return pos, [j.name for j in clip.joints], clip.fps
