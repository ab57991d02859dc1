"""`mlct bench bvh`: our BVH files as four readers import them, with their default settings.

Cleaned motions (walk, run, wave, kick from the shipped models, the clean-up on) are written in
both BVH forms: per-joint positions (every joint has position channels; what cleaned motions got
before) and rotation-only (fixed OFFSETs, rotations below the root, branch joints: what they get
now). Each file is read by mlct.data.bvh (Biovision's rule: position channels replace the OFFSET),
bvhio (PyPI), three.js's BVHLoader as it comes (scripts/bvh-read-three.mjs, needs node) and
Blender's importer (tests/blender/check_import.py, needs a Python with bpy: --blender-python), and
the 22 joints it poses are compared with the joints written. A reader that cannot run is reported
as not measured, with the reason.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mlct import SHIPPED_MODELS_DIR
from mlct.config import add_config_arguments, config_from_args

REPO = Path(__file__).resolve().parents[3]
MOTIONS = {  # name -> prompt: one of each kind of movement the models know
    "walk": "a person walks forward",
    "run": "a person runs forward",
    "wave": "a person waves with the right hand",
    "kick": "a person kicks",
}
FORMS = {"per-joint positions": False, "rotation-only": True}  # name -> write_bvh(rotation_only=)
READERS = ("mlct.data.bvh", "bvhio", "three.js BVHLoader", "Blender")


@dataclass(frozen=True)
class BvhBenchConfig:
    models: Path = SHIPPED_MODELS_DIR
    out: Path = Path("bench/bvh")
    seconds: float = 4.0
    seed: int = 0
    blender_python: Path | None = None


def _errors(got: np.ndarray, want: np.ndarray) -> dict:
    distance = np.linalg.norm(got - want, axis=-1)
    return {"max_mm": float(distance.max() * 1e3), "mean_mm": float(distance.mean() * 1e3)}


def without_branches(joints: np.ndarray, names: list[str], parents: list[int], rest: np.ndarray) -> dict:
    """The error a rotation-only file would have with one rotation per joint and no branch joints:
    the bone solver's rotations (a best fit over pelvis's and spine3's children) on median OFFSETs,
    by forward kinematics (reader-independent)."""
    from mlct.motion_io.skeleton_fit import fit_skeleton, forward_kinematics

    fit = fit_skeleton(joints, names, parents, rest)
    offsets = np.broadcast_to(fit.offsets, fit.translations.shape).copy()
    offsets[:, 0] = fit.translations[:, 0]
    return _errors(forward_kinematics(fit.parents, offsets, fit.local_rotations), joints)


def read_mlct(path: Path, names: list[str]) -> np.ndarray:
    from mlct.data.bvh import read_bvh_positions

    positions, file_names, _ = read_bvh_positions(path)
    return positions[:, [file_names.index(n) for n in names]]


def read_bvhio(path: Path, names: list[str]) -> np.ndarray:
    import bvhio

    root = bvhio.readAsHierarchy(str(path))
    by_name = {joint.Name: joint for joint, *_ in root.layout()}
    frames = len(by_name[names[0]].Keyframes)
    out = np.empty((frames, len(names), 3))
    for f in range(frames):
        root.loadPose(f, recursive=True)
        out[f] = [tuple(by_name[n].PositionWorld) for n in names]
    return out


def read_three(paths: list[Path], names: list[str], fps: float, scratch: Path) -> dict[Path, np.ndarray]:
    request = scratch / "three.json"
    request.write_text(json.dumps({"names": names, "fps": fps, "files": [str(p) for p in paths]}))
    script = REPO / "scripts" / "bvh-read-three.mjs"
    done = subprocess.run(["node", str(script), str(request)], cwd=REPO, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(done.stderr.strip().splitlines()[-1] if done.stderr.strip() else "node failed")
    result = json.loads(done.stdout)
    return {p: np.asarray(result[str(p)]) for p in paths}


def read_blender(
    cases: list[tuple[Path, Path]], names: list[str], fps: float, python: Path, scratch: Path
) -> dict[Path, dict]:
    """{bvh: {max_mm, mean_mm}} from tests/blender/check_import.py, each file against its .npy."""
    files = scratch / "blender.json"
    report = scratch / "blender_report.json"
    rows = [{"name": str(b), "file": str(b), "reference": str(r), "fps": fps} for b, r in cases]
    rows = [row | {"joint_names": names} for row in rows]
    files.write_text(json.dumps({"cases": rows}))
    script = REPO / "tests" / "blender" / "check_import.py"
    done = subprocess.run(
        [str(python), str(script), "--manifest", str(files), "--out", str(report)],
        cwd=REPO, capture_output=True, text=True,
    )
    if done.returncode != 0:
        raise RuntimeError(done.stderr.strip().splitlines()[-1] if done.stderr.strip() else "Blender failed")
    out = {}
    for case in json.loads(report.read_text())["cases"]:
        if "error" in case:
            raise RuntimeError(f"{case['name']}: {case['error']}")
        out[Path(case["name"])] = {"max_mm": case["max_error_m"] * 1e3, "mean_mm": case["mean_error_m"] * 1e3}
    return out


def _blender_python(config: BvhBenchConfig) -> Path | None:
    if config.blender_python is not None:
        return config.blender_python
    env = os.environ.get("MLCT_BLENDER_PYTHON")
    default = REPO / ".venv-blender" / "bin" / "python"
    return Path(env) if env else (default if default.exists() else None)


def cleaned_motions(pipeline, seconds: float, seed: int) -> dict[str, np.ndarray]:
    """MOTIONS generated at the models' default NFE and ω and cleaned up, as the product writes them."""
    from mlct.inference.cleanup import cleanup

    nfe, omega = (pipeline.controls[k]["default"] for k in ("nfe", "omega"))
    return {motion: cleanup(pipeline.generate(prompt, int(nfe), float(omega), seconds, seed).joints)
            for motion, prompt in MOTIONS.items()}


def run_bvh_bench(config: BvhBenchConfig) -> list[Path]:
    from mlct.eval.report import provenance, write_bench_files
    from mlct.inference.onnx_pipeline import OnnxPipeline
    from mlct.motion_io import write_bvh

    pipeline = OnnxPipeline(config.models, threads=1)
    names = list(pipeline.joint_names)
    nfe, omega = (pipeline.controls[k]["default"] for k in ("nfe", "omega"))
    scratch = Path(tempfile.mkdtemp(prefix="mlct-bvh-bench-"))
    try:
        files: dict[tuple[str, str], Path] = {}
        joints: dict[str, np.ndarray] = {}
        naive: dict[str, dict] = {}
        for motion, cleaned in cleaned_motions(pipeline, config.seconds, config.seed).items():
            joints[motion] = cleaned
            np.save(scratch / f"{motion}.npy", joints[motion])
            parents = list(pipeline.parents)
            naive[motion] = without_branches(joints[motion], names, parents, pipeline.rest_pose)
            for form, rotation_only in FORMS.items():
                path = scratch / f"{motion}-{'rotations' if rotation_only else 'positions'}.bvh"
                write_bvh(
                    path, joints[motion], pipeline.fps, names, pipeline.parents, rotation_only=rotation_only
                )
                files[(motion, form)] = path
        results: dict[str, dict] = {reader: {} for reader in READERS}
        skipped: dict[str, str] = {}

        def record(reader: str, measure) -> None:
            try:
                for (motion, form), error in measure().items():
                    results[reader].setdefault(form, {})[motion] = error
            except (RuntimeError, OSError, ImportError) as e:
                skipped[reader] = str(e)

        def each(read) -> dict:
            return {k: _errors(read(p, names), joints[k[0]]) for k, p in files.items()}

        record("mlct.data.bvh", lambda: each(read_mlct))
        if importlib.util.find_spec("bvhio") is None:
            skipped["bvhio"] = "bvhio is not installed (pip install -e '.[dev]')"
        else:
            record("bvhio", lambda: each(read_bvhio))
        if shutil.which("node") is None:
            skipped["three.js BVHLoader"] = "node is not on PATH"
        else:
            def three() -> dict:
                read = read_three(list(files.values()), names, pipeline.fps, scratch)
                return {k: _errors(read[p], joints[k[0]]) for k, p in files.items()}

            record("three.js BVHLoader", three)
        python = _blender_python(config)
        if python is None:
            skipped["Blender"] = "no Python with bpy: pass --blender-python or set MLCT_BLENDER_PYTHON"
        else:
            def blender() -> dict:
                cases = [(p, scratch / f"{k[0]}.npy") for k, p in files.items()]
                read = read_blender(cases, names, pipeline.fps, python, scratch)
                return {k: read[p] for k, p in files.items()}

            record("Blender", blender)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    payload = {
        "meta": provenance(),
        "motions": MOTIONS,
        "seconds": config.seconds,
        "seed": config.seed,
        "nfe": nfe,
        "omega": omega,
        "cleaned": True,
        "errors": {reader: forms for reader, forms in results.items() if reader not in skipped},
        "not_measured": skipped,
        "rotation_only_without_branch_joints": naive,
    }
    return write_bench_files(config.out, payload, render_markdown(payload))


def render_markdown(payload: dict) -> str:
    from mlct.eval.report import commit_text, markdown_table

    motions = list(payload["motions"])
    prompts = ", ".join(f'{m}: "{p}"' for m, p in payload["motions"].items())
    lines = [
        "# BVH files as readers import them",
        "",
        f"Cleaned motions ({prompts}; "
        f"{payload['seconds']:g} s, seed {payload['seed']}, NFE {payload['nfe']}, ω {payload['omega']}), "
        "written in both BVH forms and read back with each reader's default settings. Joint error: "
        "distance from each of the 22 joints the reader poses to the joint written, over every frame, "
        f"in millimetres (max / mean). Commit {commit_text(payload['meta'])}.",
        "",
    ]
    header = ["reader", "BVH form", *motions]
    rows = []
    for reader, forms in payload["errors"].items():
        for form, errors in forms.items():
            cells = [f"{errors[m]['max_mm']:.3f} / {errors[m]['mean_mm']:.3f}" for m in motions]
            rows.append([reader, form, *cells])
    lines += [markdown_table(header, rows), ""]
    for reader, why in payload["not_measured"].items():
        lines.append(f"- {reader}: not measured ({why}).")
    naive = payload["rotation_only_without_branch_joints"]
    cells = ", ".join(f"{m} {naive[m]['max_mm']:.1f} / {naive[m]['mean_mm']:.1f}" for m in motions)
    lines += [
        "",
        "Why the branch joints: with one rotation per joint (the bone solver's best fit over pelvis's "
        f"and spine3's children) and the median OFFSETs, a rotation-only file would be off by {cells} mm "
        "(max / mean; forward kinematics, whatever the reader).",
        "",
        "Per-joint positions is the form raw motions (`--no-cleanup`, clean-up unticked) are written in; "
        "rotation-only is the form of cleaned ones. three.js's BVHLoader adds position channels to the "
        "OFFSETs, where Biovision's rule (mlct.data.bvh, bvhio, Blender) replaces them: docs/EXPORTS.md.",
        "",
    ]
    return "\n".join(lines)


def run_args(args: argparse.Namespace) -> list[Path]:
    return run_bvh_bench(config_from_args(BvhBenchConfig, args))


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_config_arguments(p, BvhBenchConfig, helps={
        "out": "writes OUT.json and OUT.md",
        "blender_python": "a Python with bpy (default: $MLCT_BLENDER_PYTHON, else .venv-blender/bin/python "
                          "if present)"})
