"""`mlct bench rig`: how closely each rig preset follows our joints after rotation-only retargeting.

Cleaned motions (walk, run, wave, kick from the shipped models) are retargeted onto each preset
twice: on a rig with the motion's proportions (mlct.motion_io.rig_proportions: the preset's bones,
hierarchy, axes, units and rest directions), written as BVH and read back by mlct.data.bvh; and on
the preset's own rest pose, whose proportions are a standard adult's. Error: distance from each
driven bone to our joint times the leg-length ratio, the largest over the frames, in centimetres.
The Blender import of the same kind of files is tests/blender/rig.test.ts.
"""

from __future__ import annotations

import argparse
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mlct import SHIPPED_MODELS_DIR
from mlct.config import add_config_arguments, config_from_args
from mlct.data.skeleton import SMPL22
from mlct.motion_io.bvh_bench import MOTIONS, cleaned_motions

PRESETS = ("mixamo", "ue5", "vrm", "unity")


@dataclass(frozen=True)
class RigBenchConfig:
    models: Path = SHIPPED_MODELS_DIR
    out: Path = Path("bench/rig")
    seconds: float = 4.0
    seed: int = 0


def per_joint_cm(rig, positions: np.ndarray, want: np.ndarray) -> dict[str, float]:
    """Our joint -> the largest distance (cm) of its rig bone from `want` over the frames."""
    got = positions[:, [rig.joints[n] for n in SMPL22.joint_names]]
    worst = np.linalg.norm(got - want, axis=-1).max(axis=0) * 100
    return {n: round(float(e), 3) for n, e in zip(SMPL22.joint_names, worst, strict=True)}


def measure(joints: np.ndarray, preset: str, scratch: Path) -> dict:
    from mlct.data.bvh import read_bvh_positions
    from mlct.motion_io.retarget import retarget
    from mlct.motion_io.rig import load_rig
    from mlct.motion_io.rig_files import write_rig_bvh
    from mlct.motion_io.rig_proportions import with_proportions

    rig = with_proportions(load_rig(preset), joints)
    motion = retarget(joints, rig)
    path = scratch / f"{preset}.bvh"
    write_rig_bvh(path, motion, 20.0)
    positions, names, _ = read_bvh_positions(path)
    read = positions[:, [names.index(b) for b in rig.bones]] @ rig.axes.T * rig.unit_to_metres
    own = retarget(joints, load_rig(preset))
    return {
        "scale": round(motion.scale, 4),
        "proportioned_bvh_cm": per_joint_cm(rig, read, motion.scale * joints),
        "own_rest_pose_cm": per_joint_cm(own.rig, own.positions_metres(), own.scale * joints),
    }


def run_rig_bench(config: RigBenchConfig) -> list[Path]:
    from mlct.eval.report import provenance, write_bench_files
    from mlct.inference.onnx_pipeline import OnnxPipeline

    pipeline = OnnxPipeline(config.models, threads=1)
    nfe, omega = (pipeline.controls[k]["default"] for k in ("nfe", "omega"))
    results: dict[str, dict] = {}
    with tempfile.TemporaryDirectory(prefix="mlct-rig-bench-") as scratch:
        for motion, joints in cleaned_motions(pipeline, config.seconds, config.seed).items():
            results[motion] = {preset: measure(joints, preset, Path(scratch)) for preset in PRESETS}
    payload = {
        "meta": provenance(),
        "motions": MOTIONS,
        "seconds": config.seconds,
        "seed": config.seed,
        "nfe": nfe,
        "omega": omega,
        "errors": results,
    }
    return write_bench_files(config.out, payload, render_markdown(payload))


def render_markdown(payload: dict) -> str:
    from mlct.eval.report import commit_text, markdown_table

    motions = list(payload["motions"])
    lines = [
        "# Motions on character rigs: retargeting error per preset and joint",
        "",
        f"Cleaned motions ({', '.join(motions)}; {payload['seconds']:g} s, seed {payload['seed']}, "
        f"NFE {payload['nfe']}, ω {payload['omega']}) retargeted with rotations alone "
        "(mlct.motion_io.retarget). Error: the largest distance over the frames from each driven bone "
        "to our joint times the rig's leg-length ratio, in centimetres. Commit "
        f"{commit_text(payload['meta'])}.",
        "",
        "## On a rig with the motion's proportions (BVH written and read back)",
        "",
    ]
    header = ["motion", "preset", "max", *SMPL22.joint_names]

    def table(key: str) -> str:
        rows = []
        for motion in motions:
            for preset, r in payload["errors"][motion].items():
                cells = r[key]
                rows.append(
                    [motion, preset, f"{max(cells.values()):.2f}", *(f"{cells[n]:.2f}" for n in cells)]
                )
        return markdown_table(header, rows, tight=True)

    lines += [
        table("proportioned_bvh_cm"),
        "",
        "What is left is the pelvis's and spine3's side children (hips, collars): the rig holds them at "
        "its rest offsets, and a motion that bends the pelvis against the spine (the kick) moves them.",
        "",
        "## On the preset's own rest pose (a standard adult; the rig keeps its proportions)",
        "",
        table("own_rest_pose_cm"),
        "",
        "Here the error is the difference in proportions, not the solver: every bone still points "
        "along ours (tests/python/test_rig_retarget.py). Give the rig your character's rest pose "
        "(docs/EXPORTS.md, Your rig).",
        "",
    ]
    return "\n".join(lines)


def run_args(args: argparse.Namespace) -> list[Path]:
    return run_rig_bench(config_from_args(RigBenchConfig, args))


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_config_arguments(p, RigBenchConfig, helps={"out": "writes OUT.json and OUT.md"})
