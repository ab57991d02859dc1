"""BVH reading: hierarchy and motion parsing, forward kinematics, resampling, retargeting.

Conventions: rotation channels are applied in the order listed (intrinsic), so
"Zrotation Xrotation Yrotation" means R = Rz @ Rx @ Ry. A joint's position channels
replace the matching axes of its OFFSET (the Biovision convention, and what the Bandai files
use: their position channels repeat the offsets).
"""

from __future__ import annotations

import functools
import json
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from mlct.data.skeleton import SMPL22, SkeletonLayout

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


def _hierarchy_tokens(lines: list[str]) -> list[tuple[str, int]]:
    """(token, 1-based line number) for every token of the HIERARCHY lines."""
    return [(tok, n) for n, line in enumerate(lines, 1) for tok in line.split()]


def _parse_hierarchy(lines: list[str]) -> list[BVHJoint]:
    tokens = _hierarchy_tokens(lines)
    if not tokens or tokens[0][0] != "HIERARCHY":
        raise BVHError("does not start with HIERARCHY")
    joints: list[BVHJoint] = []
    stack: list[int] = []
    n_channels = 0
    i = 1
    pending_end_site = False
    while i < len(tokens):
        tok, line = tokens[i]
        try:
            if tok in ("ROOT", "JOINT"):
                if tok == "ROOT" and joints:
                    raise BVHError(f"line {line}: more than one ROOT")
                if tok == "JOINT" and not stack:
                    raise BVHError(f"line {line}: JOINT outside the ROOT's braces")
                parent = stack[-1] if stack else -1
                joints.append(BVHJoint(name=tokens[i + 1][0], parent=parent, offset=np.zeros(3)))
                i += 2
            elif tok == "End":
                pending_end_site = True
                i += 2  # "End Site"
            elif tok == "{":
                stack.append(-2 if pending_end_site else len(joints) - 1)
                pending_end_site = False
                i += 1
            elif tok == "}":
                if not stack:
                    raise BVHError(f"line {line}: unbalanced braces in HIERARCHY (a '}}' too many)")
                stack.pop()
                i += 1
            elif tok == "OFFSET":
                off = np.array([float(v) for v, _ in tokens[i + 1 : i + 4]])
                if off.shape != (3,) or not np.all(np.isfinite(off)):
                    raise ValueError("OFFSET needs 3 finite numbers")
                if stack and stack[-1] >= 0:
                    joints[stack[-1]].offset = off
                i += 4
            elif tok == "CHANNELS":
                if not joints:
                    raise BVHError(f"line {line}: CHANNELS before any joint")
                count = int(tokens[i + 1][0])
                names = [t for t, _ in tokens[i + 2 : i + 2 + count]]
                if len(names) != count or any(
                    n[1:] not in ("position", "rotation") or n[0] not in "XYZxyz" for n in names
                ):
                    raise BVHError(f"line {line}: bad CHANNELS line for joint {joints[-1].name}")
                joints[-1].channels = names
                joints[-1].channel_start = n_channels
                n_channels += count
                i += 2 + count
            else:
                raise BVHError(f"line {line}: unexpected token {tok!r} in HIERARCHY")
        except (IndexError, ValueError) as e:
            if isinstance(e, BVHError):
                raise
            raise BVHError(f"line {line}: malformed HIERARCHY ({e})") from None
    if stack:
        raise BVHError(
            f"unbalanced braces in HIERARCHY ({len(stack)} still open at MOTION, line {len(lines) + 1})"
        )
    if not joints:
        raise BVHError("no joints")
    return joints


def _parse_motion(lines: list[str], first_line: int, n_channels: int) -> tuple[float, np.ndarray]:
    """(frame time, (frames, channels) values) from the lines after MOTION; line numbers in
    errors count from `first_line`, the line of the first of `lines`."""
    numbered = [(first_line + k, ln) for k, ln in enumerate(lines) if ln.strip()]
    if (
        len(numbered) < 2
        or not numbered[0][1].strip().startswith("Frames:")
        or not numbered[1][1].strip().startswith("Frame Time:")
    ):
        raise BVHError(f"line {first_line - 1}: MOTION section lacks 'Frames:' / 'Frame Time:'")
    try:
        n_frames = int(numbered[0][1].split(":")[1])
        frame_time = float(numbered[1][1].split(":")[1])
    except ValueError:
        raise BVHError(f"line {numbered[0][0]}: unreadable frame count or frame time") from None
    if n_frames <= 0:
        raise BVHError(f"line {numbered[0][0]}: zero-length clip (Frames: {n_frames})")
    if not np.isfinite(frame_time) or frame_time <= 0:
        raise BVHError(f"line {numbered[1][0]}: bad frame time {frame_time}")
    rows = numbered[2 : 2 + n_frames]
    if len(rows) < n_frames:
        end = numbered[-1][0]
        raise BVHError(f"truncated: header says {n_frames} frames, file has {len(rows)} (ends at line {end})")
    try:
        values = np.array(" ".join(r for _, r in rows).split(), dtype=np.float64)
    except ValueError:
        bad = next(n for n, r in rows if not _numeric(r))
        raise BVHError(f"line {bad}: non-numeric value in MOTION data") from None
    if values.size != n_frames * n_channels:
        k, (n, r) = next((k, nr) for k, nr in enumerate(rows) if len(nr[1].split()) != n_channels)
        raise BVHError(
            f"line {n}: wrong channel count: expected {n_channels} values per frame, got "
            f"{len(r.split())} (first bad frame {k})"
        )
    motion = values.reshape(n_frames, n_channels)
    if not np.all(np.isfinite(motion)):
        k = int(np.flatnonzero(~np.all(np.isfinite(motion), axis=1))[0])
        raise BVHError(f"line {rows[k][0]}: NaN or infinite values in MOTION data (frame {k})")
    return frame_time, motion


def _numeric(row: str) -> bool:
    try:
        np.array(row.split(), dtype=np.float64)
    except ValueError:
        return False
    return True


_MOTION_LINE = re.compile(r"^[ \t]*MOTION[ \t]*\r?$", re.MULTILINE)


def parse_bvh(text: str) -> BVHClip:
    """Parse BVH text; raises BVHError with a one-line reason that names the line where it can."""
    m = _MOTION_LINE.search(text)
    if not m:
        raise BVHError("no MOTION section")
    head = text[: m.start()].splitlines()
    joints = _parse_hierarchy(head)
    n_channels = sum(len(j.channels) for j in joints)
    motion_line = len(head) + 1
    frame_time, motion = _parse_motion(text[m.end() :].splitlines()[1:], motion_line + 1, n_channels)
    return BVHClip(joints=joints, frame_time=frame_time, motion=motion)


LFS_POINTER = "version https://git-lfs.github.com/spec/"


def read_bvh(path: str | Path) -> BVHClip:
    try:
        text = Path(path).read_text(encoding="utf-8", errors="strict")
    except UnicodeDecodeError:
        raise BVHError("not a text file") from None
    if text.startswith(LFS_POINTER):
        raise BVHError("a Git LFS pointer, not BVH data: run `git lfs pull` in the repository it came from")
    if not text.strip():
        raise BVHError("empty file")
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


UNMAPPED = "?"  # a mapping template's mark for a joint the user still has to name


@dataclass(frozen=True)
class SkeletonMap:
    """How one source skeleton maps onto a target layout: data, not code (skeletons/*.json).

    File format: {"name", "unit_to_metres", "up_axis": "y" | "z", "joints": {SMPL joint: BVH
    joint name, or {"lerp": [BVH joint a, BVH joint b, weight of b]} for a joint the rig lacks}};
    other keys (description, bvh_joints, help) are notes for people."""

    name: str
    unit_to_metres: float
    up_axis: str
    joints: dict[str, str | dict]
    path: str = ""

    @classmethod
    def load(cls, name_or_path: str | Path, layout: SkeletonLayout = SMPL22) -> SkeletonMap:
        """A mapping file, or the name of a shipped one; raises a one-line ValueError."""
        path = Path(name_or_path)
        if not path.suffix and not path.exists():
            path = SKELETON_DIR / f"{name_or_path}.json"
        if not path.is_file():
            raise FileNotFoundError(
                f"{name_or_path}: no such mapping file (shipped mappings: {', '.join(shipped_names())})"
            )
        try:
            d = json.loads(path.read_text(encoding="utf-8"))
        except json.JSONDecodeError as e:
            raise ValueError(f"{path}: not valid JSON (line {e.lineno}: {e.msg})") from None
        except UnicodeDecodeError:
            raise ValueError(f"{path}: not UTF-8 text") from None
        return cls.from_dict(d, str(path), layout)

    @classmethod
    def from_dict(cls, d: object, where: str, layout: SkeletonLayout = SMPL22) -> SkeletonMap:
        if not isinstance(d, dict):
            raise ValueError(f"{where}: a mapping must be a JSON object")
        missing = [k for k in ("unit_to_metres", "up_axis", "joints") if k not in d]
        if missing:
            raise ValueError(f"{where}: missing key(s) {', '.join(missing)}")
        try:
            unit = float(d["unit_to_metres"])
        except (TypeError, ValueError):
            unit = float("nan")
        if not (np.isfinite(unit) and unit > 0):
            raise ValueError(f"{where}: unit_to_metres must be a positive number (0.01 for centimetres)")
        up = str(d["up_axis"]).lower()
        if up not in ("y", "z"):
            raise ValueError(f"{where}: up_axis must be \"y\" or \"z\", not {d['up_axis']!r}")
        joints = d["joints"]
        if not isinstance(joints, dict):
            raise ValueError(f"{where}: joints must map each SMPL joint to a BVH joint name")
        _check_joint_specs(joints, where, layout)
        name = str(d.get("name") or Path(where).stem)
        return cls(name=name, unit_to_metres=unit, up_axis=up, joints=joints, path=where)

    def source_names(self) -> set[str]:
        names: set[str] = set()
        for spec in self.joints.values():
            names.update([spec] if isinstance(spec, str) else spec["lerp"][:2])
        return names

    def unmatched(self, clip: BVHClip) -> list[str]:
        """The target joints whose source joints the clip lacks, in layout order."""
        have = {j.name for j in clip.joints}
        return [
            target
            for target, spec in self.joints.items()
            if not ({spec} if isinstance(spec, str) else set(spec["lerp"][:2])) <= have
        ]

    def matches(self, clip: BVHClip) -> bool:
        return not self.unmatched(clip)

    def describe(self) -> str:
        shipped = not self.path or Path(self.path).parent == SKELETON_DIR
        return self.name if shipped else f"{self.name} ({self.path})"


def _check_joint_specs(joints: dict, where: str, layout: SkeletonLayout) -> None:
    unknown = [k for k in joints if k not in layout.joint_names]
    if unknown:
        raise ValueError(
            f"{where}: unknown {layout.name} joint name(s) {', '.join(unknown)}; "
            f"the names are {', '.join(layout.joint_names)}"
        )
    absent = [k for k in layout.joint_names if k not in joints]
    if absent:
        raise ValueError(f"{where}: no entry for {layout.name} joint(s) {', '.join(absent)}")
    todo = [k for k in layout.joint_names if joints[k] == UNMAPPED]
    if todo:
        raise ValueError(
            f"{where}: {', '.join(todo)} still marked {UNMAPPED!r}: set each to a BVH joint name "
            "(the file's bvh_joints lists them)"
        )
    for k in layout.joint_names:
        spec = joints[k]
        if isinstance(spec, str) and spec:
            continue
        lerp = spec.get("lerp") if isinstance(spec, dict) else None
        if not (
            isinstance(lerp, list)
            and len(lerp) == 3
            and all(isinstance(n, str) and n for n in lerp[:2])
            and isinstance(lerp[2], int | float)
            and 0 <= lerp[2] <= 1
        ):
            raise ValueError(
                f"{where}: joints.{k} must be a BVH joint name or "
                '{"lerp": [joint a, joint b, weight 0-1]}'
            )


def shipped_names() -> list[str]:
    return [p.stem for p in sorted(SKELETON_DIR.glob("*.json"))]


@functools.cache
def _shipped_maps() -> tuple[SkeletonMap, ...]:
    return tuple(SkeletonMap.load(p) for p in sorted(SKELETON_DIR.glob("*.json")))


def available_maps() -> list[SkeletonMap]:
    return list(_shipped_maps())


def detect_map(clip: BVHClip, maps: list[SkeletonMap] | None = None) -> SkeletonMap:
    """The first shipped mapping whose joints the clip has; else one line naming the closest."""
    maps = maps or available_maps()
    for m in maps:
        if m.matches(clip):
            return m
    closest = min(maps, key=lambda m: len(m.unmatched(clip)))
    lacks = closest.unmatched(clip)
    which = f"any of the {len(lacks)} SMPL joints" if len(lacks) == len(closest.joints) else ", ".join(lacks)
    raise BVHError(
        f"unknown skeleton: the closest shipped mapping, {closest.name}, finds no joint for {which}; "
        "write a mapping with `mlct skeleton-template CLIP.bvh --out my_rig.json` and pass --skeleton "
        "my_rig.json"
    )


def check_fits(clip: BVHClip, smap: SkeletonMap) -> None:
    """A chosen mapping must name joints the clip has."""
    missing = smap.unmatched(clip)
    if missing:
        names = sorted(smap.source_names() - {j.name for j in clip.joints})
        raise BVHError(
            f"mapping {smap.describe()} names joint(s) the file lacks: {', '.join(names)} "
            f"(for {', '.join(missing)})"
        )


def retarget(
    clip: BVHClip, positions: np.ndarray, smap: SkeletonMap, layout: SkeletonLayout = SMPL22
) -> np.ndarray:
    """Map source global positions (F, Jsrc, 3) onto the layout's joints, in metres, Y up."""
    out = np.empty((positions.shape[0], layout.num_joints, 3))
    for j, name in enumerate(layout.joint_names):
        spec = smap.joints[name]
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
    return convert_bvh(path, fps, smap, layout)[0]


def convert_bvh(
    path: str | Path, fps: float = 20.0, smap: SkeletonMap | None = None, layout: SkeletonLayout = SMPL22
) -> tuple[np.ndarray, SkeletonMap]:
    """bvh_to_joints, and the mapping it used (`smap`, or the shipped one the file matched).
    Forward kinematics runs over every joint of the file, so the rotations of joints no mapping
    names (twist bones between a shoulder and an elbow, say) still move the joints below them."""
    clip = read_bvh(path)
    if smap is None:
        smap = detect_map(clip)
    else:
        check_fits(clip, smap)
    quats, trans = local_transforms(clip)
    quats, trans = resample(quats, trans, clip.fps, fps)
    parents = [j.parent for j in clip.joints]
    joints = retarget(clip, forward_kinematics(parents, quats, trans), smap, layout)
    if not np.all(np.isfinite(joints)):
        raise BVHError("non-finite joint positions after forward kinematics")
    return joints.astype(np.float32), smap


def read_bvh_positions(path: str | Path) -> tuple[np.ndarray, list[str], float]:
    """Global positions of every BVH joint at the file's own rate: (F, J, 3) source units, names, fps."""
    clip = read_bvh(path)
    quats, trans = local_transforms(clip)
    pos = forward_kinematics([j.parent for j in clip.joints], quats, trans)
    return pos, [j.name for j in clip.joints], clip.fps
