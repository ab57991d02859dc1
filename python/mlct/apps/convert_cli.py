"""`mlct convert walk.glb --to fbx`: a GLB as FBX, for Unity and Unreal, through Blender.

The conversion runs in a Python that has bpy (Blender as a module, as the Blender tests use:
`python3.11 -m venv .venv-blender && .venv-blender/bin/pip install bpy==5.0.1`): --blender, else
$MLCT_BLENDER_PYTHON, else the repository's .venv-blender. Without one it says how to get one and
writes nothing. mlct.apps.blender_fbx is the script that runs there.
"""

from __future__ import annotations

import argparse
import os
import subprocess
from pathlib import Path

import pygltflib

from mlct.data.skeleton import FPS

REPO = Path(__file__).resolve().parents[3]
SCRIPT = Path(__file__).with_name("blender_fbx.py")
TARGETS = ("fbx",)
HOW = "python3.11 -m venv .venv-blender && .venv-blender/bin/pip install bpy==5.0.1"


def blender_python(given: str | None) -> Path:
    """The Python with bpy to run the conversion in; a one-line error where there is none."""
    candidates = (
        [given] if given else [os.environ.get("MLCT_BLENDER_PYTHON"), str(REPO / ".venv-blender/bin/python")]
    )
    for candidate in filter(None, candidates):
        path = Path(candidate)
        if path.is_file():
            probe = subprocess.run([str(path), "-c", "import bpy"], capture_output=True, text=True)
            if probe.returncode == 0:
                return path
            if given:
                raise ValueError(f"--blender {given}: cannot import bpy; make one with `{HOW}`")
        elif given:
            raise ValueError(f"--blender {given}: no such Python")
    raise ValueError(
        f"FBX needs Blender's bpy and none was found: make it with `{HOW}` or pass --blender PYTHON"
    )


def motion_fps(source: Path) -> float:
    """The GLB's key rate: the first animation's second key time (ours: 1 / 20 s)."""
    doc = pygltflib.GLTF2.load_binary(str(source))
    if not doc.animations:
        raise ValueError(f"{source}: no animation in it")
    accessor = doc.accessors[doc.animations[0].samplers[0].input]
    if accessor.count < 2 or not accessor.max or accessor.max[0] <= 0:
        return float(FPS)
    return round((accessor.count - 1) / accessor.max[0], 6)


def convert(source: Path, target: Path, blender: str | None = None) -> Path:
    if source.suffix.lower() != ".glb":
        raise ValueError(
            f"{source}: mlct convert reads a .glb (write one with `mlct generate ... --out walk.glb`)"
        )
    if not source.is_file():
        raise FileNotFoundError(f"{source}: no such file")
    python = blender_python(blender)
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


def _cmd_convert(args: argparse.Namespace) -> int:
    source = Path(args.file)
    target = Path(args.out) if args.out else source.with_suffix(f".{args.to}")
    print(f"wrote {convert(source, target, args.blender)}")
    return 0


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("convert", help="a .glb from mlct generate as FBX, through Blender (bpy)")
    p.add_argument("file", help="the .glb to convert")
    p.add_argument("--to", choices=TARGETS, default="fbx", help="the format to write (default fbx)")
    p.add_argument("--out", help="the file to write (default: the input's name with the new suffix)")
    p.add_argument("--blender", help="a Python with bpy (default: $MLCT_BLENDER_PYTHON, else .venv-blender)")
    p.set_defaults(func=_cmd_convert)
