"""`mlct skeleton-template CLIP.bvh --out my_rig.json`: a skeleton mapping guessed from a BVH file.

The guess reads the hierarchy more than the names, so it holds across naming schemes (Mixamo
`mixamorig:LeftUpLeg`, Reallusion CC/iClone `CC_Base_L_Thigh`, CMU `LeftUpLeg` under `LHipJoint`,
the Unreal mannequin's `thigh_l`, Bandai's `UpperLeg_L`): names find only the hands, the feet, the
toes, the head and the side of each; the elbow and shoulder are the joints above a hand, the
knee and hip those above a foot, the pelvis is where the legs and the spine meet, the chest
(spine3) where the arms meet, the neck the chest's child towards the head, and spine1/spine2 are
picked along the joints between pelvis and chest. Finger, twist, roll, end and IK bones are
never picked, nor are the branch joints of mlct's own rotation-only BVH (their rotations still
reach the mapped joints: conversion runs forward kinematics over every joint). A joint it cannot
place is written as "?" for the user to fill in; `mlct prepare-data --skeleton` refuses a mapping
that still has one.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mlct.data.bvh import UNMAPPED, BVHClip, available_maps, forward_kinematics, local_transforms, read_bvh
from mlct.data.skeleton import SMPL22

# words that mark bones the SMPL skeleton has no place for
FINGER_WORDS = {"thumb", "index", "middle", "mid", "ring", "pinky", "pinkie", "little", "finger", "fingers",
                "metacarpal", "carpal"}
HELPER_WORDS = {"twist", "roll", "share", "end", "nub", "site", "top", "ik", "pole", "target", "ctrl",
                "prop", "weapon", "jaw", "eye", "eyes", "tongue", "teeth", "breast", "attach", "socket",
                "dummy", "helper", "corrective"}
TOE_WORDS = {"toe", "toes", "toebase", "ball"}
LEFT, RIGHT = {"l", "left"}, {"r", "right"}
UNITS = {1.0: "metres", 0.01: "centimetres", 0.001: "millimetres", 0.0254: "inches"}
ADULT_LEG_M = 0.85  # hip to ankle, for telling the units apart
LEG_RANGE_M = (0.4, 1.3)  # a child's to a tall adult's: outside it, no unit is guessed


def name_tokens(name: str) -> list[str]:
    """'mixamorig:LeftUpLeg' -> ['left', 'up', 'leg']; 'CC_Base_L_Thigh' -> ['cc', 'base', 'l', 'thigh']."""
    base = re.split(r"[:|]", name)[-1]
    return [t.lower() for t in re.findall(r"[A-Z]+(?=[A-Z][a-z])|[A-Z]?[a-z]+|[A-Z]+|\d+", base)]


def side_of(name: str) -> str | None:
    tokens = set(name_tokens(name))
    if tokens & LEFT and not tokens & RIGHT:
        return "l"
    if tokens & RIGHT and not tokens & LEFT:
        return "r"
    return None


def is_helper(name: str) -> bool:
    """A finger, twist, end or other bone that no SMPL joint stands for."""
    return bool(set(name_tokens(name)) & (FINGER_WORDS | HELPER_WORDS))


@dataclass
class _Tree:
    names: list[str]
    parents: list[int]

    def ancestors(self, j: int) -> list[int]:
        out = []
        while self.parents[j] >= 0:
            j = self.parents[j]
            out.append(j)
        return out

    def path_down(self, top: int, j: int) -> list[int]:
        """The joints below `top` down to `j` (inclusive), top first; [] if `top` is not above `j`."""
        up = [j, *self.ancestors(j)]
        return list(reversed(up[: up.index(top)])) if top in up else []

    def common_ancestor(self, joints: list[int]) -> int:
        lines = [[j, *self.ancestors(j)] for j in joints]
        shared = set(lines[0]).intersection(*lines[1:])
        return next(j for j in lines[0] if j in shared)

    def helper_free_parent(self, j: int) -> int:
        """The nearest joint above `j` that is not a helper bone (-1 if none)."""
        return next((a for a in self.ancestors(j) if not is_helper(self.names[a])), -1)

    def shallowest(self, want: set[str], side: str | None, avoid: set[str] = frozenset()) -> int:
        """The joint nearest the root whose name has one of `want` and is on `side`; -1 if none."""
        found = [
            j
            for j, n in enumerate(self.names)
            if set(name_tokens(n)) & want
            and not set(name_tokens(n)) & avoid
            and not is_helper(n)
            and side_of(n) == side
        ]
        return min(found, key=lambda j: len(self.ancestors(j)), default=-1)


@dataclass
class Guess:
    joints: dict[str, str | dict]  # SMPL joint -> BVH joint name, {"lerp": [...]}, or UNMAPPED
    unit_to_metres: float | None
    up_axis: str | None
    leg_length: float | None  # hip to ankle, in the file's units

    @property
    def unmapped(self) -> list[str]:
        return [k for k, v in self.joints.items() if v == UNMAPPED]


def _limb(tree: _Tree, end: int, branch: int) -> list[int]:
    """[end, its joint above, the one above that], skipping helpers; -1 where the limb runs out
    before `branch` (the spine joint the limb hangs from)."""
    out = [end]
    while len(out) < 3 and out[-1] >= 0:
        up = tree.helper_free_parent(out[-1])
        out.append(up if up >= 0 and up != branch and up not in tree.ancestors(branch) else -1)
    return out + [-1] * (3 - len(out))


def _spine(tree: _Tree, pelvis: int, chest: int) -> dict[str, str | dict]:
    """spine1 just above the pelvis, spine2 halfway up to the chest; a point between two joints
    where the rig has too few (Bandai's has one joint between pelvis and chest)."""
    names = tree.names
    between = [names[j] for j in tree.path_down(pelvis, chest)[:-1] if not is_helper(names[j])]
    gap = "the rig has no joint here"
    if len(between) >= 2:
        return {"spine1": between[0], "spine2": between[len(between) // 2]}
    if len(between) == 1:
        return {"spine1": between[0], "spine2": {"lerp": [between[0], names[chest], 0.5], "why": gap}}
    return {
        "spine1": {"lerp": [names[pelvis], names[chest], round(1 / 3, 4)], "why": gap},
        "spine2": {"lerp": [names[pelvis], names[chest], round(2 / 3, 4)], "why": gap},
    }


def branch_joints(clip: BVHClip) -> set[int]:
    """Joints that are a branch of mlct's rotation-only BVH (mlct.motion_io.rigid_fit): on their
    parent (OFFSET zero), with one child, named "<parent>_to_<child>"."""
    out = set()
    for j, joint in enumerate(clip.joints):
        kids = [c for c in clip.joints if c.parent == j]
        if joint.parent >= 0 and len(kids) == 1 and not np.any(joint.offset):
            if joint.name == f"{clip.joints[joint.parent].name}_to_{kids[0].name}":
                out.add(j)
    return out


def guess_joints(clip: BVHClip) -> dict[str, str | dict]:
    """SMPL joint -> BVH joint (or lerp between two), UNMAPPED where the hierarchy does not say."""
    tree = _Tree([j.name for j in clip.joints], [j.parent for j in clip.joints])
    branches = branch_joints(clip)
    names = tree.names
    out: dict[str, str | dict] = {k: UNMAPPED for k in SMPL22.joint_names}

    def put(smpl: str, j: int) -> None:
        if j >= 0:
            out[smpl] = names[j]

    hands = {s: tree.shallowest({"hand", "wrist"}, s) for s in "lr"}
    feet = {s: tree.shallowest({"foot", "ankle"}, s, avoid=TOE_WORDS) for s in "lr"}
    head = tree.shallowest({"head"}, None)
    if min(feet.values()) >= 0 and head >= 0:
        pelvis = tree.common_ancestor([feet["l"], feet["r"], head])
        put("pelvis", pelvis)
        for s, foot in feet.items():
            ankle, knee, hip = _limb(tree, foot, pelvis)
            put(f"{s}_ankle", ankle)
            put(f"{s}_knee", knee)
            put(f"{s}_hip", hip)
            toes = [c for c, p in enumerate(tree.parents) if p == foot and not is_helper(names[c])]
            named = [c for c in toes if set(name_tokens(names[c])) & TOE_WORDS]
            put(f"{s}_foot", (named or toes)[0] if len(named) == 1 or len(toes) == 1 else -1)
    else:
        pelvis = -1
    if min(hands.values()) >= 0 and head >= 0:
        chest = tree.common_ancestor([hands["l"], hands["r"]])
        if chest in tree.ancestors(head):
            put("spine3", chest)
            neck_path = tree.path_down(chest, head)
            put("neck", neck_path[0] if len(neck_path) >= 2 else -1)
            if pelvis >= 0 and pelvis in tree.ancestors(chest):
                out.update(_spine(tree, pelvis, chest))
        for s, hand in hands.items():
            wrist, elbow, shoulder = _limb(tree, hand, chest)
            put(f"{s}_wrist", wrist)
            put(f"{s}_elbow", elbow)
            put(f"{s}_shoulder", shoulder)
            arm = [j for j in tree.path_down(chest, hand) if j not in branches]
            collar = arm[0] if arm and shoulder >= 0 and arm[0] != shoulder else -1
            put(f"{s}_collar", collar if collar < 0 or not is_helper(names[collar]) else -1)
    put("head", head)
    return out


def _leg_length(clip: BVHClip, joints: dict[str, str | dict]) -> float | None:
    """Hip to ankle along the bones, in the file's units (rest offsets: no rotation needed)."""
    hip, ankle = joints["l_hip"], joints["l_ankle"]
    if not isinstance(hip, str) or not isinstance(ankle, str) or UNMAPPED in (hip, ankle):
        return None
    tree = _Tree([j.name for j in clip.joints], [j.parent for j in clip.joints])
    path = tree.path_down(clip.index(hip), clip.index(ankle))
    return float(sum(np.linalg.norm(clip.joints[j].offset) for j in path)) or None


def guess_unit(leg_length: float | None) -> float | None:
    """The unit in which the legs are nearest an adult's; None when no unit gives human legs."""
    if not leg_length:
        return None
    unit = min(UNITS, key=lambda u: abs(np.log(leg_length * u / ADULT_LEG_M)))
    return unit if LEG_RANGE_M[0] <= leg_length * unit <= LEG_RANGE_M[1] else None


def guess_up_axis(clip: BVHClip, joints: dict[str, str | dict]) -> str | None:
    """'y' or 'z': the axis from pelvis to head, over a spread of the clip's frames (the posed
    joints, since a root rotation can stand a rig up that lies in its rest pose)."""
    pelvis, head = joints["pelvis"], joints["head"]
    if not isinstance(pelvis, str) or UNMAPPED in (pelvis, head) or not isinstance(head, str):
        return None
    frames = np.unique(np.linspace(0, clip.num_frames - 1, min(clip.num_frames, 30)).astype(int))
    sub = BVHClip(clip.joints, clip.frame_time, clip.motion[frames])
    quats, trans = local_transforms(sub)
    pos = forward_kinematics([j.parent for j in clip.joints], quats, trans)
    up = np.median(pos[:, clip.index(head)] - pos[:, clip.index(pelvis)], axis=0)
    axis = int(np.argmax(np.abs(up)))
    return {1: "y", 2: "z"}.get(axis) if up[axis] > 0 else None


def guess(clip: BVHClip) -> Guess:
    joints = guess_joints(clip)
    leg = _leg_length(clip, joints)
    return Guess(joints, guess_unit(leg), guess_up_axis(clip, joints), leg)


def template(clip: BVHClip, name: str, source: str) -> tuple[dict, Guess]:
    g = guess(clip)
    doc = {
        "name": name,
        "description": f"guessed by mlct skeleton-template from {source}: check it, and fill in every "
        f"{UNMAPPED!r}",
        "unit_to_metres": g.unit_to_metres if g.unit_to_metres else UNMAPPED,
        "up_axis": g.up_axis or UNMAPPED,
        "joints": g.joints,
        "help": "joints: each SMPL joint -> the BVH joint at the same place on the body, or "
        '{"lerp": [joint a, joint b, weight of b]} for a point between two; finger, twist and end bones '
        "need no entry. unit_to_metres: 0.01 for centimetres. up_axis: y or z.",
        "bvh_joints": [j.name for j in clip.joints],
    }
    return doc, g


def write_template(bvh: Path, out: Path, force: bool = False) -> Guess:
    if out.exists() and not force:
        raise ValueError(f"{out}: exists; pass --force to overwrite it")
    if out.suffix.lower() != ".json":
        raise ValueError(f"{out}: a mapping is a .json file")
    try:
        clip = read_bvh(bvh)
    except FileNotFoundError:
        raise FileNotFoundError(f"{bvh}: no such BVH file") from None
    except ValueError as e:
        raise ValueError(f"{bvh}: {e}") from None
    doc, g = template(clip, out.stem, bvh.name)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=2) + "\n")
    return g


def run(bvh: Path, out: Path, force: bool = False) -> int:
    """`mlct skeleton-template`: write the template and say what it mapped and what it did not."""
    g = write_template(bvh, out, force)
    mapped = [k for k in SMPL22.joint_names if k not in g.unmapped]
    legs = f" (legs measure {g.leg_length:.4g} in the file's units)" if g.leg_length else ""
    unit = f"not guessed{legs}: set unit_to_metres in {out}"
    if g.unit_to_metres and g.leg_length:
        legs = g.leg_length * g.unit_to_metres
        unit = f"{UNITS[g.unit_to_metres]} (unit_to_metres {g.unit_to_metres}; legs {legs:.2f} m)"
    print(f"wrote {out}: {len(mapped)} of {SMPL22.num_joints} SMPL joints mapped; units: {unit}; "
          f"up axis: {g.up_axis or f'not guessed: set up_axis in {out}'}")
    print("mapped:", ", ".join(f"{k}={_spec_text(g.joints[k])}" for k in mapped))
    if g.unmapped:
        print(f"not mapped: {', '.join(g.unmapped)}: fill in each {UNMAPPED!r} in {out} (its bvh_joints "
              "lists the file's joints)")
    else:
        print("not mapped: none")
    fits = [m.name for m in available_maps() if m.matches(read_bvh(bvh))]
    if fits:
        print(f"note: the shipped mapping {fits[0]} fits {bvh.name} already; prepare-data finds it "
              "without --skeleton")
    print(f"check it, then: mlct prepare-data --source FOLDER --skeleton {out}")
    return 0


def _spec_text(spec: str | dict) -> str:
    if isinstance(spec, str):
        return spec
    a, b, w = spec["lerp"]
    return f"{a}..{b}@{w:.2f}"
