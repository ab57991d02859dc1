"""`mlct generate ... --out walk.fbx`: the motion's GLB as FBX, for Unity and Unreal, through Blender.

The conversion runs in a Python that has bpy (Blender as a module, as the Blender tests use:
`python3.11 -m venv .venv-blender && .venv-blender/bin/pip install bpy==5.0.1`): $MLCT_BLENDER_PYTHON,
else the repository's .venv-blender. Without one it says how to get one and writes nothing.
mlct.apps.blender_fbx is the script that runs there.
"""

from __future__ import annotations

import os
import subprocess
import tempfile
from collections.abc import Callable
from pathlib import Path

import pygltflib

from mlct.data.skeleton import FPS

REPO = Path(__file__).resolve().parents[3]
SCRIPT = Path(__file__).with_name("blender_fbx.py")
HOW = "python3.11 -m venv .venv-blender && .venv-blender/bin/pip install bpy==5.0.1"


def blender_python() -> Path:
    """The Python with bpy to run the conversion in; a one-line error where there is none."""
    candidates = [os.environ.get("MLCT_BLENDER_PYTHON"), str(REPO / ".venv-blender/bin/python")]
    for path in (Path(c) for c in candidates if c):
        has_bpy = path.is_file() and subprocess.run([str(path), "-c", "import bpy"], capture_output=True)
        if has_bpy and has_bpy.returncode == 0:
            return path
    raise ValueError(f"FBX needs Blender's bpy and none was found: make it with `{HOW}` "
                     "(or set MLCT_BLENDER_PYTHON to a Python that has it)")


def motion_fps(source: Path) -> float:
    """The GLB's key rate: the first animation's second key time (ours: 1 / 20 s)."""
    doc = pygltflib.GLTF2.load_binary(str(source))
    if not doc.animations:
        raise ValueError(f"{source}: no animation in it")
    accessor = doc.accessors[doc.animations[0].samplers[0].input]
    if accessor.count < 2 or not accessor.max or accessor.max[0] <= 0:
        return float(FPS)
    return round((accessor.count - 1) / accessor.max[0], 6)


def glb_to_fbx(source: Path, target: Path) -> Path:
    """target (.fbx) from source (.glb) through Blender; ValueError with Blender's last line."""
    python = blender_python()
    fps = motion_fps(source)
    target.parent.mkdir(parents=True, exist_ok=True)
    run = subprocess.run(
        [str(python), str(SCRIPT), str(source), str(target), str(fps)], capture_output=True, text=True
    )
    if run.returncode != 0 or not target.is_file():
        lines = [ln for ln in (run.stderr or run.stdout).splitlines() if ln.strip()]
        raise ValueError(
            f"Blender could not convert {source}: {lines[-1] if lines else f'exit {run.returncode}'}"
        )
    return target


def write_fbx(target: Path, write_glb: Callable[[Path], object]) -> Path:
    """target (.fbx) from the GLB that write_glb(path) writes, in a scratch folder, through Blender."""
    with tempfile.TemporaryDirectory(prefix="mlct-fbx-") as tmp:
        glb = Path(tmp) / f"{target.stem}.glb"
        write_glb(glb)
        return glb_to_fbx(glb, target)
