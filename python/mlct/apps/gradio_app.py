"""`mlct app`: a Gradio front end over OnnxPipeline, the fallback for browsers without WebGPU/WASM.

The preview is gr.Model3D showing the GLB: Gradio 6 renders it with the Babylon.js viewer,
created with animationAutoPlay, so the skinned animation plays without a rendered video.
Every request writes its files into its own temp folder (never a path from the user);
Gradio copies returned files into its cache, so our folders are swept after a TTL and
Gradio's cache by delete_cache.

Gradio, onnxruntime and scipy are imported inside the functions that use them: `mlct --help`
imports this module to register `mlct app`, and importing Gradio alone takes seconds.
"""

from __future__ import annotations

import argparse
import html
import shutil
import sys
import tempfile
import threading
import time
import weakref
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from mlct import SHIPPED_MODELS_DIR

if TYPE_CHECKING:
    import gradio as gr

    from mlct.inference.onnx_pipeline import OnnxPipeline
    from mlct.inference.timeline import Segment
    from mlct.inference.understanding import LabelTable, Understanding

DEFAULT_MODELS_DIR = SHIPPED_MODELS_DIR
MAX_PROMPT_CHARS = 1000  # refuse before tokenising; 128 tokens are far fewer characters than this
FILE_TTL_S = 600  # our copies are only needed until Gradio has copied them into its cache
CACHE_TTL_S = 3600  # how long Gradio keeps the copies users download
CONCURRENCY = 2  # generations at once: each already uses every core onnxruntime is given
MAX_QUEUE = 64


def _checked_by_handler(component: gr.Slider | gr.Number) -> None:
    """Skip the component's own range check ("Value 9 is greater than maximum value 8."), so that
    the handler's message names the control and its whole range.

    An instance attribute rather than a subclass: Gradio writes a .pyi file next to the module
    of every Component subclass.
    """
    component.preprocess = lambda payload: payload  # the handler checks type and range


def _slider(limits: dict, label: str, step: float) -> gr.Slider:
    """A slider over a manifest control; one the model only knows a single value of is shown, not offered."""
    import gradio as gr

    slider = gr.Slider(
        limits["min"],
        limits["max"],
        value=limits["default"],
        step=limits.get("step", step),
        label=label,
        interactive=limits["min"] < limits["max"],
    )
    _checked_by_handler(slider)
    return slider


class RequestFiles:
    """Per-request output folders under one root, removed after FILE_TTL_S and at exit."""

    def __init__(self, ttl_s: float = FILE_TTL_S) -> None:
        self.root = Path(tempfile.mkdtemp(prefix="mlct-gradio-"))
        self.ttl_s = ttl_s
        self._lock = threading.Lock()
        self._cleanup = weakref.finalize(self, shutil.rmtree, self.root, True)

    def new_folder(self) -> Path:
        self.sweep()
        return Path(tempfile.mkdtemp(dir=self.root))

    def sweep(self, now: float | None = None) -> None:
        cutoff = (time.time() if now is None else now) - self.ttl_s
        with self._lock:
            for folder in self.root.iterdir():
                if folder.stat().st_mtime < cutoff:
                    shutil.rmtree(folder, ignore_errors=True)

    def close(self) -> None:
        self._cleanup()


def _user_error(message: str) -> gr.Error:
    """An error shown to the user; no traceback in the server log, as nothing went wrong there."""
    import gradio as gr

    return gr.Error(message, print_exception=False)


def _check_prompt(pipeline: OnnxPipeline, prompt: object) -> str:
    if not isinstance(prompt, str):
        raise _user_error("The prompt must be text.")
    if len(prompt) > MAX_PROMPT_CHARS:
        raise _user_error(
            f"The prompt is {len(prompt)} characters long; at most {MAX_PROMPT_CHARS} are allowed."
        )
    needed = pipeline.count_tokens(prompt)
    if needed > pipeline.max_tokens:
        raise _user_error(
            f"The prompt needs {needed} tokens; at most {pipeline.max_tokens} are allowed "
            "(including the 2 special tokens). Please shorten it."
        )
    return prompt


def _check_timeline(pipeline: OnnxPipeline, text: str) -> list[Segment]:
    from mlct.apps.timeline_spec import parse_lines
    from mlct.inference.timeline import check_segments

    try:
        segments = parse_lines(text, "Timeline")
    except ValueError as e:
        raise _user_error(html.escape(str(e), quote=False)) from None
    try:
        check_segments(segments)
    except ValueError as e:
        raise _user_error(html.escape(f"Timeline: {e}", quote=False)) from None
    for segment in segments:
        _check_prompt(pipeline, segment.prompt)
    return segments


def _bar(similarity: float, width: int = 10) -> str:
    filled = round(max(0.0, min(1.0, similarity)) * width)
    return "█" * filled + "░" * (width - filled)


def understood_markdown(u: Understanding | None, table: LabelTable | None, unconditional: bool) -> str:
    """"Understood as" beside the prompt: the nearest three actions and the chosen style with their
    cosine similarity, and a notice naming the closest known pair when the prompt is far from all."""
    if unconditional:
        return "**Understood as:** nothing asked (empty prompt): unconditional motion."
    if u is None or table is None:
        return "**Understood as:** these models have no label table; the denoiser gets the prompt as it is."
    lines = ["**Understood as**", ""]
    lines += [f"- {a.replace('-', ' ')} `{_bar(s)}` {s:.2f}" for a, s in u.actions]
    lines.append(f"- style: {u.style[0].replace('-', ' ')} `{_bar(u.style[1])}` {u.style[1]:.2f}")
    if not u.known:
        lines += [
            "",
            f"⚠ This prompt is far from everything the model knows (similarity {u.similarity:.2f}). "
            f"It makes the closest known: **{u.action.replace('-', ' ')}, {u.style[0].replace('-', ' ')}**. "
            f"Known actions: {', '.join(a.replace('-', ' ') for a in table.actions)}.",
        ]
    return "\n".join(lines)


def quality_markdown(quality: dict | None) -> str:
    """What each NFE and ω buys, beside the sliders: the manifest's `quality` entry (measured offline
    on these model files by `mlct bench pairs`), as the web page's latency panel shows it."""
    if not quality:
        return ("No quality measured for these model files yet "
                "(`mlct bench pairs`, then `mlct export --only quality`).")

    def row(label: str, p: dict) -> str:
        lo, hi = p["ci"]
        return f"| {label} | {100 * p['share']:.1f}% [{100 * lo:.1f}–{100 * hi:.1f}] | {p['variety']:.3f} |"

    nfe, omega = quality["nfe_sweep"], quality["omega_sweep"]
    lines = ["**What a step and guidance buy** (measured offline)", "",
             f"| NFE (at ω {nfe['omega']:g}) | shows the asked action | variety |", "|---|---|---|"]
    lines += [row(str(p["nfe"]), p) for p in nfe["points"]]
    lines += ["", f"| ω (at NFE {omega['nfe']}) | shows the asked action | variety |", "|---|---|---|"]
    lines += [row(f"{p['omega']:g}", p) for p in omega["points"]]
    lines += ["", f"Share of generated motions the motion recogniser reads as the asked action, with its "
              f"95% interval: {quality['pairs']} (action, style) pairs × {quality['seeds']} seeds, cleaned "
              f"(`{quality['command']}`, {quality['date']})."]
    return "\n".join(lines)


def make_handler(pipeline: OnnxPipeline, files: RequestFiles) -> Callable[..., tuple]:
    """The click handler: checked inputs -> (preview GLB, [BVH, GLB, .npy], latency rows, summary,
    understood as).
    A non-blank timeline box replaces the prompt and duration: one segment per line."""
    from mlct.apps.timeline_run import generate_timeline
    from mlct.inference.cleanup import cleanup
    from mlct.inference.onnx_pipeline import ControlError
    from mlct.motion_io import write_bvh, write_glb, write_npy

    skeleton = {
        "joint_names": pipeline.joint_names,
        "parents": pipeline.parents,
        "rest_pose": pipeline.rest_pose,
    }

    def single(prompt: str, nfe: int, omega: float, seconds: float, seed: int, clean: bool):
        result = pipeline.generate(prompt, nfe, omega, seconds, seed)
        rows = [[stage, round(ms, 2)] for stage, ms in result.timings.rows()]
        joints = result.joints
        if clean:
            start = time.perf_counter()
            joints = cleanup(joints)
            rows.append(["clean-up", round((time.perf_counter() - start) * 1e3, 2)])
        notes = " Empty prompt: unconditional motion." if result.unconditional else ""
        seen = understood_markdown(result.understanding, pipeline.labels, result.unconditional)
        return joints, rows, notes, seen

    def timeline(segments: list[Segment], nfe: int, omega: float, seed: int, clean: bool):
        result = generate_timeline(pipeline, segments, {"nfe": nfe, "omega": omega, "seed": seed}, clean)
        rows = [[f"segment {k}", round(ms, 2)] for k, ms in enumerate(result.segment_ms, 1)]
        rows.append(["join", round(result.join_ms, 2)])
        if result.cleanup_ms is not None:
            rows.append(["clean-up", round(result.cleanup_ms, 2)])
        rows.append(["total", round(result.total_ms, 2)])
        seen = "**Understood as:** a timeline: each segment runs on what its own prompt was understood as."
        return result.joints, rows, f" A timeline of {len(segments)} segments.", seen

    def generate(
        prompt: str, nfe: float, omega: float, seconds: float, seed: float, clean: bool = True, plan: str = ""
    ):
        segments = _check_timeline(pipeline, plan) if isinstance(plan, str) and plan.strip() else None
        prompt = prompt if segments else _check_prompt(pipeline, prompt)
        seconds = seconds if not segments else pipeline.controls["seconds"]["default"]
        try:
            nfe, omega, seconds, seed = pipeline.check_controls(nfe, omega, seconds, seed)
        except ControlError as e:  # gr.Error renders HTML, and the message quotes the user's value
            raise _user_error(html.escape(str(e), quote=False)) from None
        clean = clean is not False
        if segments:
            joints, rows, notes, seen = timeline(segments, nfe, omega, seed, clean)
        else:
            joints, rows, notes, seen = single(prompt, nfe, omega, seconds, seed, clean)

        start = time.perf_counter()
        folder = files.new_folder()
        stem = f"mlct_seed{seed}_nfe{nfe}"  # built from checked integers only
        bvh, glb, npy = folder / f"{stem}.bvh", folder / f"{stem}.glb", folder / f"{stem}.npy"
        write_bvh(bvh, joints, pipeline.fps, **skeleton, rotation_only=clean)  # fixed bones once cleaned
        write_glb(glb, joints, pipeline.fps, **skeleton)
        write_npy(npy, joints)
        files_ms = (time.perf_counter() - start) * 1e3

        rows.append(["files (BVH, GLB, .npy)", round(files_ms, 2)])  # not part of the model's total
        cleaned = (
            " Cleaned up: feet planted, no joint below the floor, fixed bone lengths."
            if clean
            else (" Raw joints (clean-up off).")
        )
        frames = len(joints)
        summary = (
            f"{frames} frames ({frames / pipeline.fps:.2f} s), {nfe} steps, seed {seed}.{notes}{cleaned}"
        )
        return str(glb), [str(bvh), str(glb), str(npy)], rows, summary, seen

    return generate


def build_app(
    pipeline: OnnxPipeline,
    files: RequestFiles | None = None,
    concurrency: int = CONCURRENCY,
    max_queue: int = MAX_QUEUE,
) -> gr.Blocks:
    """The Blocks app, its queue configured; call .launch() on it."""
    import gradio as gr

    files = files or RequestFiles()
    c = pipeline.controls
    with gr.Blocks(
        title="MLCT text-to-motion", delete_cache=(CACHE_TTL_S, CACHE_TTL_S), analytics_enabled=False
    ) as demo:
        gr.Markdown(
            "## MLCT: text to motion\n"
            "Describe a motion; the consistency model turns it into a 20 fps skeleton in 1 to 8 steps. "
            "Files download as BVH (Blender, MotionBuilder), GLB (skinned, animated) and HumanML3D .npy."
        )
        with gr.Row():
            with gr.Column(scale=2):
                prompt = gr.Textbox(
                    label="Prompt",
                    lines=2,
                    max_lines=4,
                    placeholder=pipeline.examples[0] if pipeline.examples else "a person walks",
                )
                understood = gr.Markdown("**Understood as:** shown with each motion.")
                if pipeline.examples:
                    gr.Examples(examples=[[e] for e in pipeline.examples], inputs=[prompt], label="Examples")
                nfe = _slider(c["nfe"], "Steps (NFE)", step=1)
                omega = _slider(c["omega"], "Guidance (omega)", step=0.5)
                gr.Markdown(quality_markdown(pipeline.manifest.get("quality")))
                seconds = _slider(c["seconds"], "Duration (seconds)", step=0.1)
                seed = gr.Number(
                    value=c["seed"]["default"],
                    precision=0,
                    label=f"Seed ({c['seed']['min']} to {c['seed']['max']})",
                )
                _checked_by_handler(seed)
                clean = gr.Checkbox(
                    value=True,
                    label="Clean up (plant the feet, keep the body above the floor, fix bone lengths)",
                )
                plan = gr.Textbox(
                    value="",  # a default, so API calls that predate the box still work
                    label="Timeline (optional): one `prompt | seconds` per line, up to 60 s in all",
                    lines=3,
                    max_lines=12,
                    placeholder="a person walks forward | 4\na person waves the right hand | 3",
                )
                run = gr.Button("Generate", variant="primary")
            with gr.Column(scale=3):
                preview = gr.Model3D(
                    label="Preview (animated GLB)",
                    height=420,
                    clear_color=(0.93, 0.94, 0.96, 1.0),
                    # alpha, beta in degrees, radius in metres: close enough that the body fills the view
                    camera_position=(90, 75, 3.5),
                )
                summary = gr.Markdown()
                downloads = gr.File(
                    label="Downloads: BVH, GLB, HumanML3D .npy (T x 22 x 3)",
                    file_count="multiple",
                    interactive=False,
                )
                latency = gr.Dataframe(
                    headers=["stage", "ms"], datatype=["str", "number"], label="Latency", interactive=False
                )
        handler = make_handler(pipeline, files)
        inputs = [prompt, nfe, omega, seconds, seed, clean, plan]
        outputs = [preview, downloads, latency, summary, understood]
        run.click(handler, inputs, outputs, api_name="generate")
        prompt.submit(handler, inputs, outputs, api_visibility="private")
    demo.queue(default_concurrency_limit=concurrency, max_size=max_queue)
    return demo


def main(
    host: str = "127.0.0.1",
    port: int = 7860,
    models_dir: str | Path = DEFAULT_MODELS_DIR,
    threads: int | None = None,
) -> None:
    """Load the models and serve the app until interrupted."""
    from mlct.inference.onnx_pipeline import OnnxPipeline

    pipeline = OnnxPipeline(models_dir, threads=threads)
    c = pipeline.controls
    # one throwaway run: onnxruntime's first call allocates, and the first user should not pay for it
    pipeline.generate("", c["nfe"]["min"], c["omega"]["default"], c["seconds"]["min"], c["seed"]["default"])
    demo = build_app(pipeline)
    demo.launch(server_name=host, server_port=port, ssr_mode=False, show_error=True)


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    """Register `mlct app` (called by mlct.cli)."""
    p = sub.add_parser("app", help="serve the Gradio app (text -> motion with the exported ONNX models)")
    p.add_argument("--host", default="127.0.0.1", help="interface to bind (default: this machine only)")
    p.add_argument("--port", type=int, default=7860)
    p.add_argument("--models-dir", type=Path, default=DEFAULT_MODELS_DIR, help="folder with manifest.json")
    p.add_argument("--threads", type=int, help="onnxruntime threads per model (default: all cores)")
    p.set_defaults(func=lambda a: main(host=a.host, port=a.port, models_dir=a.models_dir, threads=a.threads))


if __name__ == "__main__":  # python -m mlct.apps.gradio_app [--port N ...] is `mlct app`
    parser = argparse.ArgumentParser(prog="python -m mlct.apps.gradio_app")
    add_subcommands(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["app", *sys.argv[1:]])
    args.func(args)
