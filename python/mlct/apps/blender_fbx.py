"""GLB -> FBX inside Blender: run by mlct.apps.fbx (`mlct generate --out x.fbx`) with a Python
that has bpy (Blender as a module).

    python blender_fbx.py IN.glb OUT.fbx FPS

Blender's own importer and exporter do the work: the GLB's armature, skin and animation come in
at the file's frame rate, and the FBX carries them with every frame keyed (no key reduction, no
leaf bones added), in Blender's default FBX axes (Y up, as Unity and Unreal read them). Only
bpy and the standard library: Blender's Python has no mlct.
"""

from __future__ import annotations

import sys

import bpy


def convert(source: str, target: str, fps: float) -> None:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = round(fps), 1.0  # one glTF key per frame
    if bpy.ops.import_scene.gltf(filepath=source) != {"FINISHED"}:
        raise RuntimeError(f"{source}: Blender's glTF importer failed")
    actions = [o.animation_data.action for o in scene.objects if o.animation_data and o.animation_data.action]
    if not actions:
        raise RuntimeError(f"{source}: no animation to convert")
    start, end = actions[0].frame_range
    scene.frame_start, scene.frame_end = int(round(start)), int(round(end))  # the baked range
    result = bpy.ops.export_scene.fbx(
        filepath=target,
        object_types={"ARMATURE", "MESH"},
        add_leaf_bones=False,
        bake_anim=True,
        bake_anim_use_all_actions=False,
        bake_anim_use_nla_strips=False,
        bake_anim_simplify_factor=0.0,
    )
    if result != {"FINISHED"}:
        raise RuntimeError(f"{target}: Blender's FBX exporter failed")


if __name__ == "__main__":
    src, dst, rate = sys.argv[-3:]
    try:
        convert(src, dst, float(rate))
    except Exception as error:  # one line for mlct generate to show
        print(f"error: {error}", file=sys.stderr)
        sys.exit(1)
