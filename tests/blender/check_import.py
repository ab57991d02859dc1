"""Import exported motions into Blender (bpy, Blender as a Python module) and report what it sees.

Run by tests/blender/blender.test.ts with the Blender venv's Python:
    .venv-blender/bin/python tests/blender/check_import.py --manifest files.json --out report.json
files.json: {"cases": [{"name", "file" (.bvh, .glb or .fbx), "reference" (.npy, (T, J, 3) metres, Y up,
facing +Z), "fps", optional "joint_names" (the bones compared with the reference's joints, in its
order) and "bvh_options"}]}. Each file is imported into a fresh scene with Blender's default import
settings except those docs/EXPORTS.md tells users to set: for BVH "Scene FPS" and "Scene
Duration", for glTF the scene frame rate set to the motion's before the import. The report holds,
per case: bone names and parents, scene fps, the frames the animation keys, the largest and the
mean distance between a bone head and its reference joint over every frame, and per bone the cosine
between its rest head->tail and the direction to its child (the mean of its children where it has several, the
incoming bone where it has none).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import bpy
import numpy as np
from mathutils import Vector

# Blender is Z up; both importers turn the files' Y up, +Z forward into Blender's Z up, -Y forward
CONTRACT_TO_BLENDER = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def fresh_scene() -> bpy.types.Scene:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return bpy.context.scene


def import_file(path: Path, fps: float, bvh_options: dict | None = None) -> tuple[bpy.types.Object, int]:
    """Import with the settings docs/EXPORTS.md gives (bvh_options: those it gives for a rig's BVH,
    global_scale for centimetres, axis_forward/axis_up for Z up); returns the armature and the
    scene frame of the motion's first frame."""
    scene = fresh_scene()
    if path.suffix.lower() == ".bvh":
        result = bpy.ops.import_anim.bvh(
            filepath=str(path), update_scene_fps=True, update_scene_duration=True, **(bvh_options or {})
        )
        first = 1  # the importer's default start frame
    elif path.suffix.lower() in (".glb", ".gltf"):
        scene.render.fps, scene.render.fps_base = round(fps), 1.0  # keys at t * fps: one per frame
        result = bpy.ops.import_scene.gltf(filepath=str(path))
        first = 0  # glTF keys start at t = 0
    elif path.suffix.lower() == ".fbx":  # mlct generate --out x.fbx, for a rig: Blender's FBX importer, defaults
        scene.render.fps, scene.render.fps_base = round(fps), 1.0
        result = bpy.ops.import_scene.fbx(filepath=str(path))
        first = 1  # the importer's default animation offset
    else:
        raise ValueError(f"{path}: expected a .bvh, .glb or .fbx file")
    if result != {"FINISHED"}:
        raise RuntimeError(f"{path}: Blender's importer returned {result}")
    armatures = [o for o in scene.objects if o.type == "ARMATURE"]
    if len(armatures) != 1:
        raise RuntimeError(f"{path}: expected one armature, Blender made {len(armatures)}")
    return armatures[0], first


def keyed_frames(armature: bpy.types.Object) -> list[float]:
    """The frames at which the armature's animation has keys (union over its curves)."""
    animation = armature.animation_data
    if animation is None or animation.action is None:
        return []
    frames: set[float] = set()
    for layer in animation.action.layers:
        for strip in layer.strips:
            for bag in strip.channelbags:
                for curve in bag.fcurves:
                    frames.update(round(k.co[0], 4) for k in curve.keyframe_points)
    return sorted(frames)


def rest_cosines(armature: bpy.types.Object) -> dict[str, float]:
    bones = armature.data.bones
    out = {}
    for bone in bones:
        head = bone.head_local
        if bone.children:
            target = sum((c.head_local for c in bone.children), Vector()) / len(bone.children) - head
        elif bone.parent is not None:
            target = head - bone.parent.head_local
        else:
            continue
        axis = bone.tail_local - head
        out[bone.name] = float(axis.normalized().dot(target.normalized()))
    return out


def joint_errors(
    armature: bpy.types.Object, first: int, names: list[str], reference: np.ndarray
) -> np.ndarray:
    """(frames, joints) distance in metres from each named bone's head to its reference joint."""
    scene = bpy.context.scene
    want = reference @ CONTRACT_TO_BLENDER.T
    out = np.empty(reference.shape[:2])
    world = armature.matrix_world
    for f in range(reference.shape[0]):
        scene.frame_set(first + f)
        got = np.array([tuple(world @ armature.pose.bones[n].head) for n in names])
        out[f] = np.linalg.norm(got - want[f], axis=-1)
    return out


def check(case: dict) -> dict:
    path = Path(case["file"])
    reference = np.load(case["reference"], allow_pickle=False).astype(np.float64)
    armature, first = import_file(path, float(case["fps"]), case.get("bvh_options"))
    bones = armature.data.bones
    names = [b.name for b in bones]
    keys = keyed_frames(armature)
    scene = bpy.context.scene
    report = {
        "name": case["name"],
        "bones": names,
        "parents": {b.name: b.parent.name if b.parent else None for b in bones},
        "scene_fps": scene.render.fps / scene.render.fps_base,
        "scene_frames": [scene.frame_start, scene.frame_end],
        "first_frame": first,
        "keyed_frames": [keys[0], keys[-1], len(keys)] if keys else [],
        "reference_frames": int(reference.shape[0]),
        "scale": list(armature.scale),
        "rest_cosine": rest_cosines(armature),
    }
    order = case.get("joint_names", names)
    errors = joint_errors(armature, first, order, reference)
    report["max_error_m"], report["mean_error_m"] = float(errors.max()), float(errors.mean())
    report["joint_max_error_m"] = dict(zip(order, errors.max(axis=0).tolist(), strict=True))
    return report


def main() -> None:
    argv = sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else sys.argv[1:]
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--manifest", required=True, help="files.json listing the cases")
    ap.add_argument("--out", required=True, help="report.json to write")
    args = ap.parse_args(argv)
    cases = json.loads(Path(args.manifest).read_text())["cases"]
    reports = []
    for case in cases:
        try:
            reports.append(check(case))
        except Exception as error:  # one broken file must not hide the others' reports
            reports.append({"name": case["name"], "error": f"{type(error).__name__}: {error}"})
    Path(args.out).write_text(json.dumps({"blender": bpy.app.version_string, "cases": reports}, indent=1))


if __name__ == "__main__":
    main()
