"""Character rigs as data: the presets in rig_presets/*.json and the user's own files like them.

A rig file: {"name", "description", "unit_to_metres" (0.01 for centimetres), "up_axis" ("y": facing
+Z, or "z": facing -Y, as Blender and Z-up files have it; left is +X in both), "rest_pose" ("T" or
"A", a note), "joints": {each of our 22 joints: the rig bone at that place on the body}, "bones":
[{"name", "parent" (a bone listed before it, or null for the one root), "rest" (the bone's head in
the rest pose, world coordinates in the rig's units and axes)}]}. Bones no joint names (extra spine,
neck, toe ends, fingers, twist bones) keep their rest rotation when a motion drives the rig.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mlct.data.skeleton import SMPL22

PRESET_DIR = Path(__file__).with_name("rig_presets")
# rig axes -> our axes (metres aside): Y up stays; Z up, -Y forward -> Y up, +Z forward
_TO_OURS = {"y": np.eye(3), "z": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])}


class RigError(ValueError):
    """A rig file that cannot be used; the message says why in one line."""


@dataclass(frozen=True)
class Rig:
    """bones/parents in file order (parents first); rest (B, 3) heads in the rig's units and axes;
    joints: our joint -> bone index; axes (3, 3) takes rig axes to ours (Y up, +Z forward)."""

    name: str
    description: str
    unit_to_metres: float
    up_axis: str
    bones: tuple[str, ...]
    parents: tuple[int, ...]
    rest: np.ndarray
    joints: dict[str, int]
    path: str = ""

    @property
    def axes(self) -> np.ndarray:
        return _TO_OURS[self.up_axis]

    def rest_metres(self) -> np.ndarray:
        """(B, 3) rest heads in metres, Y up, facing +Z: the frame the solver works in."""
        return self.rest @ self.axes.T * self.unit_to_metres

    def offsets(self) -> np.ndarray:
        """(B, 3) each bone's head from its parent's in rig units (the root: its rest head)."""
        out = self.rest.copy()
        out[1:] -= self.rest[list(self.parents[1:])]
        return out

    def children(self, bone: int) -> list[int]:
        return [c for c, p in enumerate(self.parents) if p == bone]

    def leg_length_m(self) -> float:
        """Hip to knee to ankle in the rest pose, metres, the mean of both legs."""
        rest = self.rest_metres()
        legs = [
            np.linalg.norm(rest[self.joints[f"{s}_knee"]] - rest[self.joints[f"{s}_hip"]])
            + np.linalg.norm(rest[self.joints[f"{s}_ankle"]] - rest[self.joints[f"{s}_knee"]])
            for s in "lr"
        ]
        return float(np.mean(legs))


def preset_names() -> list[str]:
    return [p.stem for p in sorted(PRESET_DIR.glob("*.json"))]


def load_rig(name_or_path: str | Path) -> Rig:
    """A rig file, or the name of a preset; raises a one-line RigError."""
    path = Path(name_or_path)
    if path.suffix.lower() != ".json" and not path.exists():
        if str(name_or_path).lower() not in preset_names():
            raise RigError(
                f"unknown rig {str(name_or_path)!r}: the presets are {', '.join(preset_names())}, "
                "or give a rig .json file"
            )
        path = PRESET_DIR / f"{str(name_or_path).lower()}.json"
    if not path.is_file():
        raise RigError(f"{path}: no such rig file (presets: {', '.join(preset_names())})")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as e:
        raise RigError(f"{path}: not valid JSON (line {e.lineno}: {e.msg})") from None
    except UnicodeDecodeError:
        raise RigError(f"{path}: not UTF-8 text") from None
    return rig_from_dict(doc, str(path))


def rig_from_dict(d: object, where: str) -> Rig:
    if not isinstance(d, dict):
        raise RigError(f"{where}: a rig must be a JSON object")
    missing = [k for k in ("unit_to_metres", "up_axis", "joints", "bones") if k not in d]
    if missing:
        raise RigError(f"{where}: missing key(s) {', '.join(missing)}")
    unit = d["unit_to_metres"]
    if not (isinstance(unit, int | float) and np.isfinite(unit) and unit > 0):
        raise RigError(f"{where}: unit_to_metres must be a positive number (0.01 for centimetres)")
    up = str(d["up_axis"]).lower()
    if up not in _TO_OURS:
        raise RigError(f'{where}: up_axis must be "y" or "z", not {d["up_axis"]!r}')
    names, parents, rest = _bones(d["bones"], where)
    joints = _joints(d["joints"], names, parents, where)
    return Rig(
        name=str(d.get("name") or Path(where).stem),
        description=str(d.get("description", "")),
        unit_to_metres=float(unit),
        up_axis=up,
        bones=tuple(names),
        parents=tuple(parents),
        rest=rest,
        joints=joints,
        path=where,
    )


def _bones(bones: object, where: str) -> tuple[list[str], list[int], np.ndarray]:
    if not isinstance(bones, list) or not bones:
        raise RigError(f"{where}: bones must be a non-empty list of {{name, parent, rest}}")
    names: list[str] = []
    parents: list[int] = []
    rest = []
    for k, bone in enumerate(bones):
        name = bone.get("name") if isinstance(bone, dict) else None
        if not isinstance(name, str) or not name or any(ch.isspace() for ch in name):
            raise RigError(f"{where}: bones[{k}] needs a name without spaces")
        if name in names:
            raise RigError(f"{where}: bone {name!r} is listed twice")
        parent = bone.get("parent")
        if (parent is None) != (k == 0):
            raise RigError(f"{where}: bone {name!r}: only the first bone, the root, has parent null")
        if parent is not None and parent not in names:
            raise RigError(f"{where}: bone {name!r}: its parent {parent!r} must be a bone listed before it")
        head = bone.get("rest")
        if not (
            isinstance(head, list)
            and len(head) == 3
            and all(isinstance(v, int | float) and np.isfinite(v) for v in head)
        ):
            raise RigError(f"{where}: bone {name!r}: rest must be 3 numbers (its head in the rest pose)")
        names.append(name)
        parents.append(-1 if parent is None else names.index(parent))
        rest.append([float(v) for v in head])
    return names, parents, np.array(rest)


def _joints(joints: object, names: list[str], parents: list[int], where: str) -> dict[str, int]:
    """Our joint -> bone index; each mapped bone's nearest mapped ancestor must be its joint's parent's."""
    if not isinstance(joints, dict):
        raise RigError(f"{where}: joints must map each of our joints to a rig bone")
    unknown = [k for k in joints if k not in SMPL22.joint_names]
    if unknown:
        raise RigError(
            f"{where}: joints: unknown joint(s) {', '.join(unknown)}; "
            f"ours are {', '.join(SMPL22.joint_names)}"
        )
    absent = [k for k in SMPL22.joint_names if k not in joints]
    if absent:
        raise RigError(f"{where}: joints: no bone for {', '.join(absent)}")
    lacking = [f"{k} -> {v!r}" for k, v in joints.items() if v not in names]
    if lacking:
        raise RigError(f"{where}: joints name bone(s) the rig lacks: {', '.join(lacking)}")
    index = {k: names.index(v) for k, v in joints.items()}
    shared = [k for k in index if list(index.values()).count(index[k]) > 1]
    if shared:
        raise RigError(f"{where}: joints: {' and '.join(shared)} drive one bone, {joints[shared[0]]!r}")
    by_bone = {b: k for k, b in index.items()}
    for j, joint in enumerate(SMPL22.joint_names):
        up = parents[index[joint]]
        while up >= 0 and up not in by_bone:
            up = parents[up]
        want = SMPL22.parents[j]
        have = by_bone.get(up)
        if (want < 0 and have is not None) or (want >= 0 and have != SMPL22.joint_names[want]):
            above = "no mapped bone" if have is None else f"{have}'s bone"
            expected = "none" if want < 0 else f"{SMPL22.joint_names[want]}'s"
            raise RigError(
                f"{where}: joints.{joint} = {names[index[joint]]!r} hangs from {above}, "
                f"but must hang from {expected}"
            )
    return index


def rig_dict(rig: Rig) -> dict:
    """The rig as a rig file holds it (load_rig reads it back), e.g. to save one with its own rest pose."""
    return {
        "name": rig.name,
        "description": rig.description,
        "unit_to_metres": rig.unit_to_metres,
        "up_axis": rig.up_axis,
        "joints": {k: rig.bones[b] for k, b in rig.joints.items()},
        "bones": [
            {"name": n, "parent": rig.bones[p] if p >= 0 else None, "rest": [float(v) for v in rig.rest[b]]}
            for b, (n, p) in enumerate(zip(rig.bones, rig.parents, strict=True))
        ],
    }
