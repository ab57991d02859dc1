"""A rig unlike Bandai's, built from a Bandai clip with the same motion: Reallusion CC naming
(CC_Base_*), 84 joints with fingers, toes, eyes and twist bones, 60 fps, "Xrotation Yrotation
Zrotation" channels, position channels on the two root joints only.

The body joints keep Bandai's offsets (centimetres) and rotations; the extra joints are placed so
that the mapped joints move exactly as in the Bandai clip:
- a joint inserted halfway along a bone with no rotation (CC_Base_Spine01, between Bandai's
  Spine and Chest, where the Bandai mapping interpolates spine2);
- twist bones inserted *in the chain* (right upper arm, right forearm, neck) that turn about the
  bone's own axis, with the child's rotation undoing the twist: the joints below land where they
  did only if forward kinematics composes the twist bones' rotations;
- leaf bones (fingers, toes, eyes, jaw, the other twist bones) with motion of their own.
The Euler angles and frame resampling are done here with scipy, independently of mlct.data.bvh.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

FPS = 60.0
FRAME_TIME = "0.0166667"
ORDER = "XYZ"
FINGERS = ("Thumb", "Index", "Mid", "Ring", "Pinky")
TOES = ("BigToe1", "IndexToe1", "MidToe1", "RingToe1", "PinkyToe1")
# CC name <- Bandai name, for the joints that carry the body's motion
BODY = {
    "CC_Base_BoneRoot": "joint_Root",
    "CC_Base_Hip": "Hips",
    "CC_Base_Waist": "Spine",
    "CC_Base_Spine02": "Chest",
    "CC_Base_NeckTwist01": "Neck",
    "CC_Base_Head": "Head",
    **{f"CC_Base_{s}_{cc}": f"{b}_{s}" for s in "LR" for cc, b in (
        ("Clavicle", "Shoulder"), ("Upperarm", "UpperArm"), ("Forearm", "LowerArm"), ("Hand", "Hand"),
        ("Thigh", "UpperLeg"), ("Calf", "LowerLeg"), ("Foot", "Foot"), ("ToeBase", "Toes"))},
}
# the SMPL mapping this rig should get from `mlct skeleton-template`
EXPECTED_MAPPING = {
    "pelvis": "CC_Base_Hip", "spine1": "CC_Base_Waist", "spine2": "CC_Base_Spine01",
    "spine3": "CC_Base_Spine02", "neck": "CC_Base_NeckTwist01", "head": "CC_Base_Head",
    **{f"{s.lower()}_{smpl}": f"CC_Base_{s}_{cc}" for s in "LR" for smpl, cc in (
        ("collar", "Clavicle"), ("shoulder", "Upperarm"), ("elbow", "Forearm"), ("wrist", "Hand"),
        ("hip", "Thigh"), ("knee", "Calf"), ("ankle", "Foot"), ("foot", "ToeBase"))},
}


@dataclass
class _Joint:
    name: str
    parent: int
    offset: np.ndarray
    rot: Rotation  # per frame, local
    trans: np.ndarray | None = None  # per frame, for joints with position channels
    children: list[int] = field(default_factory=list)


@dataclass
class _Source:
    names: list[str]
    offsets: np.ndarray  # (J, 3)
    rot: list[Rotation]  # per joint, per frame (60 fps)
    trans: np.ndarray  # (F, J, 3) 60 fps

    def index(self, name: str) -> int:
        return self.names.index(name)


def _read_bandai(path: Path) -> tuple[_Source, int]:
    """Bandai's local rotations and translations, resampled to 60 fps (slerp, linear)."""
    lines = path.read_text().splitlines()
    names, offsets, channels = [], [], []
    for ln in lines[: lines.index("MOTION")]:
        tok = ln.split()
        if tok and tok[0] in ("ROOT", "JOINT"):
            names.append(tok[1])
        elif tok and tok[0] == "OFFSET" and len(offsets) < len(names):
            offsets.append([float(v) for v in tok[1:4]])
        elif tok and tok[0] == "CHANNELS":
            channels.append(tok[2:])
    k = lines.index("MOTION")
    frame_time = float(lines[k + 2].split(":")[1])
    motion = np.array([[float(v) for v in ln.split()] for ln in lines[k + 3 :] if ln.strip()])
    src_t = np.arange(len(motion)) * frame_time
    n = int(np.floor(src_t[-1] * FPS + 1e-9)) + 1
    dst_t = np.arange(n) / FPS
    rots, trans, col = [], np.zeros((n, len(names), 3)), 0
    for j, chans in enumerate(channels):
        axes = "".join(c[0] for c in chans if c.endswith("rotation"))
        pos = [col + i for i, c in enumerate(chans) if c.endswith("position")]
        rot_cols = [col + i for i, c in enumerate(chans) if c.endswith("rotation")]
        r = Rotation.from_euler(axes.upper(), motion[:, rot_cols], degrees=True)
        rots.append(Slerp(src_t, r)(dst_t))
        for a in range(3):
            trans[:, j, a] = np.interp(dst_t, src_t, motion[:, pos[a]]) if pos else offsets[j][a]
        col += len(chans)
    return _Source(names, np.array(offsets), rots, trans), n


class _Builder:
    def __init__(self, src: _Source, frames: int, seed: int):
        self.src, self.frames, self.joints = src, frames, []
        self.rng = np.random.default_rng(seed)
        self.t = np.arange(frames) / FPS

    def add(self, name: str, parent: int, offset, rot: Rotation | None = None, trans=None) -> int:
        rot = rot if rot is not None else Rotation.identity(self.frames)
        self.joints.append(_Joint(name, parent, np.asarray(offset, float), rot, trans))
        if parent >= 0:
            self.joints[parent].children.append(len(self.joints) - 1)
        return len(self.joints) - 1

    def body(self, cc: str, parent: int, offset=None, rot: Rotation | None = None) -> int:
        j = self.src.index(BODY[cc])
        trans = self.src.trans[:, j] if cc in ("CC_Base_BoneRoot", "CC_Base_Hip") else None
        off = self.src.offsets[j] if offset is None else offset
        return self.add(cc, parent, off, self.src.rot[j] if rot is None else rot, trans)

    def wiggle(self, degrees: float) -> Rotation:
        """A smooth motion of its own for a leaf bone."""
        phase, speed = self.rng.uniform(0, 2 * np.pi, 3), self.rng.uniform(0.5, 2.0, 3)
        angles = degrees * np.sin(np.outer(self.t, speed) * 2 * np.pi + phase)
        return Rotation.from_euler("XYZ", angles, degrees=True)

    def twist(self, axis: np.ndarray, degrees: float) -> Rotation:
        """A turn about the bone's own axis, as twist bones do."""
        phase = self.rng.uniform(0, 2 * np.pi)
        angle = np.radians(degrees) * np.sin(self.t * 2 * np.pi * 0.7 + phase)
        return Rotation.from_rotvec(np.outer(angle, axis / np.linalg.norm(axis)))

    def in_chain_twist(self, name: str, parent: int, child_cc: str) -> tuple[int, np.ndarray, Rotation]:
        """A twist bone halfway along the bone to `child_cc`; returns it, the child's offset
        below it and the child's rotation that undoes the twist."""
        c = self.src.index(BODY[child_cc])
        bone = self.src.offsets[c]
        tw = self.twist(bone, 35.0)
        j = self.add(name, parent, bone / 2, tw)
        return j, bone / 2, tw.inv() * self.src.rot[c]

    def leaf_twists(self, prefix: str, parent: int, child_cc: str) -> None:
        bone = self.src.offsets[self.src.index(BODY[child_cc])]
        for k in (1, 2):
            self.add(f"{prefix}Twist0{k}", parent, bone * k / 3, self.twist(bone, 40.0))

    def hand(self, side: str, parent: int) -> None:
        along = self.src.offsets[self.src.index(f"Hand_{side}")]
        along = along / np.linalg.norm(along)
        spread = np.cross(along, [0, 0, 1.0])
        for f, finger in enumerate(FINGERS):
            base = along * 8 + spread * (f - 2) * 1.8
            j = self.add(f"CC_Base_{side}_{finger}1", parent, base, self.wiggle(25))
            for k in (2, 3):
                j = self.add(f"CC_Base_{side}_{finger}{k}", j, along * 3, self.wiggle(30))

    def leg(self, side: str, pelvis: int) -> None:
        thigh = self.body(f"CC_Base_{side}_Thigh", pelvis)
        self.leaf_twists(f"CC_Base_{side}_Thigh", thigh, f"CC_Base_{side}_Calf")
        calf = self.body(f"CC_Base_{side}_Calf", thigh)
        self.leaf_twists(f"CC_Base_{side}_Calf", calf, f"CC_Base_{side}_Foot")
        foot = self.body(f"CC_Base_{side}_Foot", calf)
        toe = self.body(f"CC_Base_{side}_ToeBase", foot)
        along = self.src.offsets[self.src.index(f"Toes_{side}")]
        for k, name in enumerate(TOES):
            off = along * 0.3 + np.array([0, 0, (k - 2) * 1.5])
            self.add(f"CC_Base_{side}_{name}", toe, off, self.wiggle(15))

    def arm(self, side: str, chest: int, twist_in_chain: bool) -> None:
        cc = f"CC_Base_{side}_"
        clav = self.body(f"{cc}Clavicle", chest)
        upper = self.body(f"{cc}Upperarm", clav)
        if twist_in_chain:  # Upperarm -> UpperarmTwist01 -> Forearm -> ForearmTwist01 -> Hand
            tw1, off, rot = self.in_chain_twist(f"{cc}UpperarmTwist01", upper, f"{cc}Forearm")
            self.add(f"{cc}UpperarmTwist02", upper, off, self.twist(off, 40.0))
            fore = self.body(f"{cc}Forearm", tw1, off, rot)
            tw2, off, rot = self.in_chain_twist(f"{cc}ForearmTwist01", fore, f"{cc}Hand")
            self.add(f"{cc}ForearmTwist02", fore, off, self.twist(off, 40.0))
            hand = self.body(f"{cc}Hand", tw2, off, rot)
        else:  # CC's own layout: the twist bones hang off the arm bones
            self.leaf_twists(f"CC_Base_{side}_Upperarm", upper, f"CC_Base_{side}_Forearm")
            fore = self.body(f"CC_Base_{side}_Forearm", upper)
            self.leaf_twists(f"CC_Base_{side}_Forearm", fore, f"CC_Base_{side}_Hand")
            hand = self.body(f"CC_Base_{side}_Hand", fore)
        self.hand(side, hand)

    def build(self) -> list[_Joint]:
        root = self.body("CC_Base_BoneRoot", -1)
        hip = self.body("CC_Base_Hip", root)
        pelvis = self.add("CC_Base_Pelvis", hip, [0, 0, 0])
        for side in "LR":
            self.leg(side, pelvis)
        waist = self.body("CC_Base_Waist", hip)
        chest_bone = self.src.offsets[self.src.index("Chest")]
        mid = self.add("CC_Base_Spine01", waist, chest_bone / 2)  # halfway, no rotation of its own
        chest = self.body("CC_Base_Spine02", mid, chest_bone / 2)
        neck = self.body("CC_Base_NeckTwist01", chest)
        tw, off, rot = self.in_chain_twist("CC_Base_NeckTwist02", neck, "CC_Base_Head")
        head = self.body("CC_Base_Head", tw, off, rot)
        self.add("CC_Base_JawRoot", head, [2.0, 0, 3.0], self.wiggle(10))
        for side, x in (("L", 3.0), ("R", -3.0)):
            self.add(f"CC_Base_{side}_Eye", head, [8.0, x, 6.0], self.wiggle(10))
        self.arm("L", chest, twist_in_chain=False)
        self.arm("R", chest, twist_in_chain=True)
        return self.joints


def _write(joints: list[_Joint], frames: int, out: Path) -> None:
    lines = ["HIERARCHY"]

    def emit(j: int, depth: int) -> None:
        jt, pad = joints[j], "  " * depth
        lines.append(f"{pad}{'ROOT' if jt.parent < 0 else 'JOINT'} {jt.name}")
        lines.append(f"{pad}{{")
        lines.append(f"{pad}  OFFSET {' '.join(f'{v:.6f}' for v in jt.offset)}")
        pos = "Xposition Yposition Zposition " if jt.trans is not None else ""
        n = 6 if jt.trans is not None else 3
        lines.append(f"{pad}  CHANNELS {n} {pos}Xrotation Yrotation Zrotation")
        for c in jt.children:
            emit(c, depth + 1)
        if not jt.children:
            end = f"{pad}    OFFSET 0.000000 1.000000 0.000000"
            lines.extend([f"{pad}  End Site", f"{pad}  {{", end, f"{pad}  }}"])
        lines.append(f"{pad}}}")

    emit(0, 0)
    order: list[int] = []

    def walk(j: int) -> None:
        order.append(j)
        for c in joints[j].children:
            walk(c)

    walk(0)
    cols = []
    for j in order:
        if joints[j].trans is not None:
            cols.append(joints[j].trans)
        cols.append(joints[j].rot.as_euler(ORDER, degrees=True))
    values = np.concatenate(cols, axis=1)
    lines += ["MOTION", f"Frames: {frames}", f"Frame Time: {FRAME_TIME}"]
    lines += [" ".join(f"{v:.6f}" for v in row) for row in values]
    out.write_text("\n".join(lines) + "\n")


def write_cc_rig(bandai_bvh: Path, out: Path, seed: int = 0) -> None:
    """`bandai_bvh`'s motion on the CC-like rig, written to `out`."""
    src, frames = _read_bandai(bandai_bvh)
    _write(_Builder(src, frames, seed).build(), frames, out)
