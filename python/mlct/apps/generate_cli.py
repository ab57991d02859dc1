"""`mlct generate "a person waves" --out wave.bvh --out wave.glb`: text -> motion files.
`mlct generate --timeline plan.yaml --out plan.glb`: several prompts joined into one motion
(mlct.apps.timeline_spec reads the file, mlct.inference.timeline joins the segments).

By default it runs the shipped ONNX export (public/models) through mlct.inference.onnx_pipeline, the same
models, sampler and seeded noise as the browser; the controls' ranges and defaults come from that
export's manifest.json. `--run RUN_DIR` samples a PyTorch stage-2 run with
mlct.inference.generate.Generator instead. Every --out is written from the same joints through
mlct.motion_io (BVH, GLB, .npy) or mlct.apps.render (GIF/MP4), after the contact-aware clean-up
(mlct.inference.cleanup; `--no-cleanup` writes the raw joints). A cleaned motion's bones keep
one length, so its BVH is rotation-only below the root; a raw one's carries per-joint positions.
Timings are per component, in milliseconds.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import time
import unicodedata
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mlct import SHIPPED_MODELS_DIR
from mlct.apps.plan_follow import plan_for, plan_warnings, timeline_segments
from mlct.apps.timeline_run import generate_timeline
from mlct.apps.timeline_spec import read_timeline
from mlct.data.skeleton import FPS, SMPL22
from mlct.inference.cleanup import cleanup
from mlct.inference.generate import Generator, seconds_to_frames
from mlct.inference.onnx_pipeline import ModelFileError, OnnxPipeline, load_manifest
from mlct.inference.understanding import LabelTable, Understanding
from mlct.motion_io.rig import Rig, load_rig, preset_names


@dataclass(frozen=True)
class Skeleton:
    """What the motion writers need beside the joints."""

    fps: float
    joint_names: list[str]
    parents: list[int]


SMPL22_SKELETON = Skeleton(float(FPS), list(SMPL22.joint_names), list(SMPL22.parents))


@dataclass(frozen=True)
class Motion:
    """One generated motion as the CLI reports and writes it."""

    joints: np.ndarray  # (T, J, 3) metres, Y up
    skeleton: Skeleton
    unconditional: bool
    truncated: bool
    timing: str  # total and per-stage milliseconds, for the summary line
    understood: str | None = None  # "understood as: ..." (ONNX models with a label table)
    far: str | None = None  # the warning for a prompt far from every (action, style) the model knows


# ---------------------------------------------------------------------------- writers
Writer = Callable[[Path, np.ndarray, Skeleton, str, bool], list[Path]]  # ..., title, cleaned


def _write_npy(path: Path, joints: np.ndarray, skeleton: Skeleton, title: str, cleaned: bool) -> list[Path]:
    from mlct.motion_io.arrays import write_npy

    write_npy(path, joints)
    return [path]


def _write_bvh(path: Path, joints: np.ndarray, skeleton: Skeleton, title: str, cleaned: bool) -> list[Path]:
    from mlct.motion_io.bvh_writer import write_bvh

    write_bvh(path, joints, skeleton.fps, skeleton.joint_names, skeleton.parents, rotation_only=cleaned)
    return [path]


def _write_glb(path: Path, joints: np.ndarray, skeleton: Skeleton, title: str, cleaned: bool) -> list[Path]:
    from mlct.motion_io.glb_writer import write_glb

    write_glb(path, joints, skeleton.fps, skeleton.joint_names, skeleton.parents)
    return [path]


def _write_animation(
    path: Path, joints: np.ndarray, skeleton: Skeleton, title: str, cleaned: bool
) -> list[Path]:
    """A stick-figure .gif or .mp4, plus the .png strip of key poses beside it."""
    import imageio.v2 as imageio

    from mlct.apps.render import render_frames, render_strip

    gif = path.suffix.lower() == ".gif"
    every = 2 if gif else 1  # GIF at half rate keeps files small
    frames = render_frames(joints, title=title, every=every)
    if gif:
        imageio.mimsave(path, frames, duration=every / skeleton.fps, loop=0)
    else:
        imageio.mimsave(path, frames, fps=skeleton.fps, macro_block_size=1)
    return [path, render_strip(joints, path.with_suffix(".png"), title=title)]


def _write_fbx(path: Path, joints: np.ndarray, skeleton: Skeleton, title: str, cleaned: bool) -> list[Path]:
    """The GLB converted through Blender (mlct.apps.fbx), for Unity and Unreal."""
    from mlct.apps.fbx import write_fbx

    return [write_fbx(path, lambda glb: _write_glb(glb, joints, skeleton, title, cleaned))]


WRITERS: dict[str, Writer] = {
    ".bvh": _write_bvh,
    ".glb": _write_glb,
    ".fbx": _write_fbx,
    ".npy": _write_npy,
    ".gif": _write_animation,
    ".mp4": _write_animation,
}
OUTPUT_FORMATS = tuple(WRITERS)
MP4_BACKENDS = ("imageio_ffmpeg", "av")  # imageio writes MP4 through either


RIG_FORMATS = (".bvh", ".glb", ".fbx")  # the files --rig writes on the character's skeleton


def write_motion(
    path: Path,
    joints: np.ndarray,
    skeleton: Skeleton = SMPL22_SKELETON,
    title: str = "",
    cleaned: bool = False,
    rig: Rig | None = None,
) -> list[Path]:
    """Write one motion in the format the suffix names; returns every file written. `cleaned`
    (fixed bone lengths) writes a BVH with rotations alone below the root; `rig` writes BVH and
    GLB on that character's skeleton (mlct.motion_io.retarget) instead of ours."""
    writer = WRITERS.get(path.suffix.lower())
    if writer is None:
        raise ValueError(f"{path}: --out must end in one of {', '.join(OUTPUT_FORMATS)}")
    path.parent.mkdir(parents=True, exist_ok=True)
    if rig is not None and path.suffix.lower() in RIG_FORMATS:
        return _write_on_rig(path, joints, skeleton, rig)
    return writer(path, joints, skeleton, title, cleaned)


def _write_on_rig(path: Path, joints: np.ndarray, skeleton: Skeleton, rig: Rig) -> list[Path]:
    from mlct.motion_io.retarget import retarget
    from mlct.motion_io.rig_files import write_rig_bvh, write_rig_glb

    if tuple(skeleton.joint_names) != SMPL22.joint_names:
        raise ValueError(f"--rig needs our 22-joint skeleton, not {len(skeleton.joint_names)} joints")
    posed = retarget(joints, rig)
    if path.suffix.lower() == ".bvh":
        write_rig_bvh(path, posed, skeleton.fps)
    elif path.suffix.lower() == ".glb":
        write_rig_glb(path, posed, skeleton.fps)
    else:
        from mlct.apps.fbx import write_fbx

        write_fbx(path, lambda glb: write_rig_glb(glb, posed, skeleton.fps))
    return [path]


def output_paths(outs: Sequence[str]) -> list[Path]:
    """The --out paths, checked before anything is generated so that a typo costs nothing."""
    paths = list(dict.fromkeys(Path(o) for o in outs))
    for path in paths:
        if path.suffix.lower() not in WRITERS:
            raise ValueError(
                f"--out {path}: unknown extension {repr(path.suffix) if path.suffix else '(none)'}; "
                f"use one of {', '.join(OUTPUT_FORMATS)}"
            )
        if path.suffix.lower() == ".fbx":
            from mlct.apps.fbx import blender_python

            blender_python()  # no Blender: said now, before anything is generated
        if path.suffix.lower() == ".mp4" and not any(importlib.util.find_spec(m) for m in MP4_BACKENDS):
            raise ValueError(f"--out {path}: MP4 needs the imageio-ffmpeg package; write a .gif instead")
    return paths


# ---------------------------------------------------------------------------- generation
CONTROLS = ("nfe", "omega", "seconds", "seed")  # OnnxPipeline.check_controls' order
MODELS_HINT = (
    "point --models at a complete export (`mlct export --out DIR`) "
    "or restore the shipped one with `git checkout -- public/models`"
)


def resolve_controls(args: argparse.Namespace, controls: dict) -> tuple[object, ...]:
    """(nfe, omega, seconds, seed): what the user gave, else the manifest's default."""
    given = {name: getattr(args, name) for name in CONTROLS}
    return tuple(controls[name]["default"] if given[name] is None else given[name] for name in CONTROLS)


def load_pipeline(models_dir: Path) -> OnnxPipeline:
    """The ONNX export in models_dir, every file verified; a broken one is named with its remedy."""
    try:
        return OnnxPipeline(models_dir)
    except ModelFileError as e:
        raise ModelFileError(f"{e}; {MODELS_HINT}") from None


def timing_line(total: float, text: float, cluster: float, steps: Sequence[float], decode: float) -> str:
    return (
        f"{total:.1f} ms (text {text:.1f}, cluster {cluster:.2f}, "
        f"denoiser {sum(steps):.1f} over {len(steps)} step{'' if len(steps) == 1 else 's'}, "
        f"decode {decode:.1f})"
    )


def understood_line(u: Understanding) -> str:
    return f"understood as: {u.action} ({u.actions[0][1]:.2f}), style {u.style[0]} ({u.style[1]:.2f})"


def far_warning(u: Understanding, table: LabelTable) -> str:
    return (
        f"warning: the prompt is far from everything the model knows (similarity {u.similarity:.2f}, "
        f"known from {table.known_from:.2f}); it makes the closest known: {u.action}, {u.style[0]}. "
        f"Known actions: {', '.join(table.actions)}"
    )


def generate_onnx(args: argparse.Namespace) -> Motion:
    pipe = load_pipeline(Path(args.models))
    nfe, omega, seconds, seed = pipe.check_controls(*resolve_controls(args, pipe.controls))
    result = pipe.generate(args.prompt, nfe, omega, seconds, seed)
    if result.truncated:
        print(f"warning: the prompt has more than {pipe.max_tokens} tokens and was cut", file=sys.stderr)
    t = result.timings
    u = result.understanding
    return Motion(
        joints=result.joints,
        skeleton=Skeleton(pipe.fps, pipe.joint_names, pipe.parents),
        unconditional=result.unconditional,
        truncated=result.truncated,
        timing=timing_line(t.total_ms, t.text_ms, t.cluster_ms, t.denoiser_ms, t.decode_ms),
        understood=None if u is None else understood_line(u),
        far=None if u is None or u.known or pipe.labels is None else far_warning(u, pipe.labels),
    )


def load_run(run_dir: Path, models_dir: Path) -> Generator:
    if not run_dir.is_dir():
        raise FileNotFoundError(
            f"--run {run_dir}: no such run folder; give a stage-2 run from `mlct train-ct`, "
            f"or leave --run out to use the ONNX models in {models_dir}"
        )
    return Generator(run_dir)


def generate_torch(args: argparse.Namespace) -> Motion:
    """The PyTorch path; its control defaults are the export's, its ranges the run's own."""
    try:
        controls = load_manifest(Path(args.models))["controls"]
    except ModelFileError as e:
        raise ModelFileError(f"{e} (read for the control defaults); {MODELS_HINT}") from None
    nfe, omega, seconds, seed = resolve_controls(args, controls)
    frames = seconds_to_frames(seconds)
    gen = load_run(Path(args.run), Path(args.models))
    gen.check_controls(nfe, omega)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = gen.generate([args.prompt], [frames], nfe, omega, seed)
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    t = res.timings_ms
    steps = [v for k, v in t.items() if k.startswith("step")]
    return Motion(
        joints=res.joints[0],
        skeleton=SMPL22_SKELETON,
        unconditional=res.unconditional[0],
        truncated=res.truncated[0],
        timing=timing_line(t["total_ms"], t["text_ms"], t["cluster_ms"], steps, t["decode_ms"]),
    )


def printable(prompt: str) -> str:
    """The prompt without control and format characters, which a plot title would show as boxes."""
    return "".join(ch for ch in prompt if unicodedata.category(ch) not in ("Cc", "Cf"))


def cleanup_note(cleanup_ms: float | None) -> str:
    if cleanup_ms is None:
        return "raw joints, no clean-up (--no-cleanup)"
    return f"cleaned up in {cleanup_ms:.1f} ms (--no-cleanup for the raw joints)"


def clean_motion(motion: Motion, clean: bool) -> tuple[np.ndarray, str]:
    """(joints to write, what the summary line says about the clean-up)."""
    if not clean:
        return motion.joints, cleanup_note(None)
    start = time.perf_counter()
    joints = cleanup(motion.joints)
    return joints, cleanup_note((time.perf_counter() - start) * 1e3)


def raw_marked(title: str, clean: bool) -> str:
    """A rendered GIF/MP4 shows whether its joints are raw; the default (cleaned) needs no mark."""
    return title if clean else f"{title} (raw, no clean-up)"


def write_all(
    outs: Sequence[Path],
    joints: np.ndarray,
    skeleton: Skeleton,
    title: str,
    cleaned: bool,
    rig: Rig | None = None,
) -> None:
    written = [w for out in outs for w in write_motion(out, joints, skeleton, title, cleaned, rig)]
    for path in dict.fromkeys(written):  # a .gif and an .mp4 of one stem share their .png strip
        print(f"wrote {path}")


def check_inputs(args: argparse.Namespace) -> None:
    if args.timeline is None and args.prompt is None:
        raise ValueError('give a prompt (e.g. "a person waves"; "" = unconditional) or --timeline FILE')
    if args.timeline is not None:
        given = {
            "prompt": args.prompt is not None,
            "--run": args.run,
            "--seconds": args.seconds is not None,
        }
        for flag, present in given.items():
            if present:
                raise ValueError(
                    f"--timeline takes no {flag}: each segment names its prompt and seconds, "
                    "and timelines run the ONNX models"
                )


def _cmd_timeline(args: argparse.Namespace, outs: list[Path]) -> int:
    return _run_timeline(args, outs, read_timeline(Path(args.timeline)))


def _run_timeline(args: argparse.Namespace, outs: list[Path], segments: list) -> int:
    pipe = load_pipeline(Path(args.models))
    defaults = {"nfe": args.nfe, "omega": args.omega, "seed": args.seed}
    result = generate_timeline(pipe, segments, defaults, clean=args.cleanup)
    for k, cut in enumerate(result.truncated, 1):
        if cut:
            print(
                f"warning: segment {k}'s prompt has over {pipe.max_tokens} tokens and was cut",
                file=sys.stderr,
            )
    frames = len(result.joints)
    per_segment = ", ".join(f"{ms:.1f}" for ms in result.segment_ms)
    how = cleanup_note(result.cleanup_ms)
    print(
        f"generated a timeline of {len(segments)} segments, {frames} frames ({frames / pipe.fps:.1f} s) "
        f"from models {args.models} in {result.total_ms:.1f} ms (segments {per_segment}; "
        f"join {result.join_ms:.2f}); {how}"
    )
    title = raw_marked(" / ".join(printable(s.prompt) or "(unconditional)" for s in segments), args.cleanup)
    skeleton = Skeleton(pipe.fps, pipe.joint_names, pipe.parents)
    write_all(outs, result.joints, skeleton, title, args.cleanup, rig_of(args))
    return 0


def rig_of(args: argparse.Namespace) -> Rig | None:
    return None if args.rig is None else load_rig(args.rig)


def _cmd_generate(args: argparse.Namespace) -> int:
    check_inputs(args)
    outs = output_paths(args.out)
    rig_of(args)  # a bad --rig costs nothing: it is read before anything is generated
    if args.timeline is not None:
        return _cmd_timeline(args, outs)
    planned = None if args.run or not args.plan else plan_for(args.prompt, Path(args.models))
    if planned is not None:
        for line in plan_warnings(planned):
            print(line, file=sys.stderr)
        segments = timeline_segments(planned)
        if len(segments) > 1:
            if args.seconds is not None:
                raise ValueError(
                    f"the prompt plans {len(segments)} segments, each with its own seconds: say them in "
                    'the prompt ("for 3 seconds") or give --no-plan to generate it as one'
                )
            print("planned: " + " / ".join(f"{s.prompt} ({s.seconds:g} s)" for s in segments))
            return _run_timeline(args, outs, segments)
    motion = generate_torch(args) if args.run else generate_onnx(args)
    if motion.unconditional:
        print("empty prompt: generating an unconditional motion")
    if motion.understood:
        print(motion.understood)
    if motion.far:
        print(motion.far, file=sys.stderr)
    joints, how = clean_motion(motion, args.cleanup)
    frames = len(joints)
    source = f"run {args.run}" if args.run else f"models {args.models}"
    seconds = frames / motion.skeleton.fps
    print(f"generated {frames} frames ({seconds:.1f} s) from {source} in {motion.timing}; {how}")
    title = raw_marked("(unconditional)" if motion.unconditional else printable(args.prompt), args.cleanup)
    write_all(outs, joints, motion.skeleton, title, args.cleanup, rig_of(args))
    return 0


# ---------------------------------------------------------------------------- command line
def _number(value: float) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)  # seeds stay whole


def _control_help(name: str, what: str) -> str:
    """Help text with the shipped export's range and default, read from its manifest."""
    try:
        limits = load_manifest(SHIPPED_MODELS_DIR)["controls"][name]
        shipped = (
            f"{_number(limits['min'])} to {_number(limits['max'])}, default {_number(limits['default'])}"
        )
    except (ModelFileError, KeyError, TypeError, ValueError):
        shipped = "see its controls"
    return f"{what}; range and default from the models' manifest.json (shipped: {shipped})"


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    formats = ", ".join(OUTPUT_FORMATS)
    p = sub.add_parser("generate", help=f"text -> motion as {formats} (the shipped ONNX models by default)")
    p.add_argument(
        "prompt", nargs="?", help='e.g. "a person waves the right hand" ("" = unconditional); or --timeline'
    )
    p.add_argument(
        "--timeline",
        metavar="FILE",
        help="several prompts joined into one motion (up to 60 s): a JSON or YAML list of "
        "{prompt, seconds, seed?, nfe?, omega?}, or text with one `prompt | seconds` per line; "
        "--nfe/--omega/--seed are the defaults of segments that do not name their own",
    )
    p.add_argument(
        "--no-plan",
        dest="plan",
        action="store_false",
        help="generate the prompt as one segment (default: a prompt of several parts in sequence is "
        "planned, mlct plan, and its parts joined like a timeline)",
    )
    p.add_argument(
        "--no-cleanup",
        dest="cleanup",
        action="store_false",
        help="write the raw generated joints (default: the contact-aware clean-up of docs/CLEANUP.md)",
    )
    p.add_argument(
        "--models",
        type=Path,
        default=SHIPPED_MODELS_DIR,
        help="ONNX export folder with manifest.json (default: the shipped public/models)",
    )
    p.add_argument(
        "--run", help="sample this PyTorch stage-2 run folder instead (nfe and omega ranges: the run's)"
    )
    p.add_argument(
        "--nfe", type=int, help=_control_help("nfe", "network evaluations (DDIM steps for diffusion)")
    )
    p.add_argument("--omega", type=float, help=_control_help("omega", "guidance scale"))
    p.add_argument("--seconds", type=float, help=_control_help("seconds", "duration in seconds"))
    p.add_argument("--seed", type=int, help=_control_help("seed", "noise seed"))
    p.add_argument(
        "--rig",
        metavar="NAME_OR_FILE",
        help=f"write .bvh and .glb on a character's skeleton, rotations only below the root: a preset "
        f"({', '.join(preset_names())}) or a rig .json like them (docs/EXPORTS.md, Your rig)",
    )
    p.add_argument(
        "--out",
        action="append",
        required=True,
        help=f"output file, repeatable: {formats} (gif/mp4 add a .png strip)",
    )
    p.set_defaults(func=_cmd_generate)
