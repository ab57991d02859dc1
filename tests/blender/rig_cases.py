"""Rigs and references for tests/blender/rig.test.ts, from joints `mlct generate` wrote (.npy).

Run with the project's Python: .venv/bin/python tests/blender/rig_cases.py --joints walk.npy --out DIR
Per preset it writes DIR/<preset>.json, the preset's bones, hierarchy, axes and units with the
motion's proportions (mlct.motion_io.rig_proportions), and DIR/<preset>-reference.npy, the joints times
the rig's leg-length ratio (what its driven bones must follow); DIR/cases.json lists, per preset and
format, the file `mlct generate --rig DIR/<preset>.json` is to write (the .fbx: through Blender, from
the .glb), the bones that stand for our
joints, the rig's parents and the BVH import settings docs/EXPORTS.md gives for it.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from mlct.data.skeleton import FPS, SMPL22
from mlct.motion_io.retarget import leg_length_m
from mlct.motion_io.rig import load_rig, rig_dict
from mlct.motion_io.rig_proportions import with_proportions

PRESETS = ("mixamo", "ue5", "vrm", "unity")


def bvh_options(unit: float, up: str) -> dict:
    """Blender's BVH import settings for a rig's file: metres, and its axes where Z is up."""
    options: dict = {"global_scale": unit}
    if up == "z":
        options.update(axis_forward="Y", axis_up="Z")
    return options


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--joints", required=True, type=Path)
    ap.add_argument("--out", required=True, type=Path)
    args = ap.parse_args()
    joints = np.load(args.joints).astype(np.float64)
    cases = []
    for preset in PRESETS:
        rig = with_proportions(load_rig(preset), joints)
        rig_file = args.out / f"{preset}.json"
        rig_file.write_text(json.dumps(rig_dict(rig), indent=1))
        reference = args.out / f"{preset}-reference.npy"
        np.save(reference, (rig.leg_length_m() / leg_length_m(joints) * joints).astype(np.float32))
        parents = {b: rig.bones[p] if p >= 0 else None for b, p in zip(rig.bones, rig.parents, strict=True)}
        for fmt in ("bvh", "glb", "fbx"):
            cases.append(
                {
                    "name": f"{preset} {fmt}",
                    "preset": preset,
                    "rig": str(rig_file),
                    "file": str(args.out / f"{preset}.{fmt}"),
                    "reference": str(reference),
                    "fps": float(FPS),
                    "joint_names": [rig.bones[rig.joints[n]] for n in SMPL22.joint_names],
                    "parents": parents,
                    "bvh_options": bvh_options(rig.unit_to_metres, rig.up_axis),
                }
            )
    (args.out / "cases.json").write_text(json.dumps({"cases": cases}, indent=1))


if __name__ == "__main__":
    main()
