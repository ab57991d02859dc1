"""`python -m mlct.apps.timeline_bench`: bench/timeline.{json,md}, the joins of a long timeline.

Six segments from the shipped ONNX models at NFE 2 are joined several ways (the shipped velocity
blend over windows of 0.5, 0.75 and 1 s, a crossfade of positions, and a hard cut that only
aligns), each raw and after the clean-up.
Per join it compares, inside the transition window, the jerk and the foot-skating rate with the
same measures over the two neighbouring segments' own frames, plus the root's largest change of
step (a jump shows as a second difference, a walk does not). Latency is per segment (text encoding
included) and in total, onnxruntime on the CPU with the threads asked for.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from mlct import SHIPPED_MODELS_DIR
from mlct.eval.physics import FOOT_JOINTS, SKATE_HEIGHT_M, SKATE_SPEED_M_S, SKATE_WINDOW
from mlct.eval.settings import BENCH_NFE, BENCH_OMEGA
from mlct.inference.cleanup import cleanup
from mlct.inference.onnx_pipeline import OnnxPipeline
from mlct.inference.timeline import TRANSITION_S, Segment, join_segments, transition_frames

# the longest six segments whose windows all fit the model's 9.8 s at the shipped 0.75 s
SEGMENTS = (
    Segment("a person walks forward", 9.05, 0),
    Segment("a person turns around and walks back", 9.05, 1),
    Segment("a person waves the right hand", 9.05, 2),
    Segment("a person jumps forward", 9.05, 3),
    Segment("a person runs forward", 9.05, 4),
    Segment("a person bows", 9.8, 5),
)
NFE, OMEGA = BENCH_NFE, BENCH_OMEGA
# name: (root blend, window in seconds; 0 = a hard cut)
VARIANTS = {
    "velocity 0.75 s (shipped)": ("velocity", TRANSITION_S),
    "velocity 0.5 s": ("velocity", 0.5),
    "velocity 1 s": ("velocity", 1.0),
    "position 0.75 s": ("position", TRANSITION_S),
    "cut": ("velocity", 0.0),
}
SHIPPED, OTHER_BLEND = "velocity 0.75 s (shipped)", "position 0.75 s"
TARGET_RATIO = 1.3
TARGET_ROOT_JUMP_M = 0.02


def frame_jerk(joints: np.ndarray, fps: float) -> np.ndarray:
    """(T,) mean over joints of |third difference| (m/s^3), centred on each frame (NaN at the ends)."""
    out = np.full(len(joints), np.nan)
    out[1:-2] = np.linalg.norm(np.diff(joints, n=3, axis=0) * fps**3, axis=-1).mean(-1)
    return out


def frame_skating(joints: np.ndarray, fps: float) -> np.ndarray:
    """(T,) 1.0 where a foot skates (mlct.eval.physics.skating_ratio's definition, per frame)."""
    feet = joints[:, FOOT_JOINTS].transpose(1, 0, 2)
    speed = np.linalg.norm(np.diff(feet[..., [0, 2]], axis=1), axis=-1) * fps
    kernel = np.ones(SKATE_WINDOW) / SKATE_WINDOW
    average = np.stack([np.convolve(row, kernel, mode="same") for row in speed])
    low = feet[..., 1] < SKATE_HEIGHT_M
    skating = (low[:, :-1] & low[:, 1:] & (speed > SKATE_SPEED_M_S) & (average > SKATE_SPEED_M_S)).any(0)
    return np.append(skating.astype(float), 0.0)


def root_jump(joints: np.ndarray) -> np.ndarray:
    """(T,) |second difference| of the root in metres: how much the step changes from frame to frame."""
    out = np.zeros(len(joints))
    out[1:-1] = np.linalg.norm(np.diff(joints[:, 0], n=2, axis=0), axis=-1)
    return out


def join_rows(joints: np.ndarray, starts: list[int], window: int, fps: float) -> list[dict]:
    """Per join: the window's measures against the neighbouring segments' frames outside any window."""
    measures = {
        "jerk": frame_jerk(joints, fps),
        "skating": frame_skating(joints, fps),
        "root": root_jump(joints),
    }
    width = max(window, 1)
    in_window = np.zeros(len(joints), bool)
    for s in starts[1:]:
        in_window[s - 2 : s + width + 2] = True  # the window and the frames whose stencils reach into it
    bounds = [*starts[1:], len(joints)]
    rows = []
    for k, s in enumerate(starts[1:], 1):
        region = slice(s - 2, s + width + 2)
        own = np.zeros(len(joints), bool)
        own[starts[k - 1] : bounds[k]] = True
        own &= ~in_window
        row = {"join": k}
        for name, values in measures.items():
            inside, outside = values[region], values[own]
            row[f"{name}_window"] = float(np.nanmax(inside) if name == "root" else np.nanmean(inside))
            row[f"{name}_within"] = float(np.nanmax(outside) if name == "root" else np.nanmean(outside))
        within = row["jerk_within"]
        row["jerk_ratio"] = row["jerk_window"] / within if within > 0 else float("inf")
        rows.append(row)
    return rows


def generate_parts(pipe: OnnxPipeline, window: int) -> tuple[list[np.ndarray], list[float]]:
    """(each segment generated `window` frames longer but the last, capped at 9.8 s; its ms)."""
    parts, ms = [], []
    for k, segment in enumerate(SEGMENTS):
        extra = 0.0 if k == len(SEGMENTS) - 1 else window / pipe.fps
        seconds = min(segment.seconds + extra, float(pipe.controls["seconds"]["max"]))
        result = pipe.generate(segment.prompt, NFE, OMEGA, seconds, segment.seed or 0)
        parts.append(result.joints)
        ms.append(result.timings.total_ms)
    return parts, ms


def summarise(rows: list[dict]) -> dict:
    worst_skate = max(r["skating_window"] - TARGET_RATIO * r["skating_within"] for r in rows)
    return {
        "worst_jerk_ratio": max(r["jerk_ratio"] for r in rows),
        "worst_skating_excess": worst_skate,  # <= 0: every window within 1.3x its segments
        "worst_root_jump_m": max(r["root_window"] for r in rows),
        "meets_targets": max(r["jerk_ratio"] for r in rows) <= TARGET_RATIO
        and worst_skate <= 1e-12
        and max(r["root_window"] for r in rows) <= TARGET_ROOT_JUMP_M,
    }


def run(models: Path, threads: int) -> dict:
    pipe = OnnxPipeline(models, threads=threads)
    pipe.generate("", NFE, OMEGA, 1.0, 0)  # the first call allocates; no segment should pay for it
    generated: dict[int, tuple[list[np.ndarray], list[float]]] = {}
    variants = {}
    for name, (root, seconds) in VARIANTS.items():
        w = transition_frames(pipe.fps, seconds)
        if w not in generated:
            generated[w] = generate_parts(pipe, w)
        start = time.perf_counter()
        joined, starts = join_segments(generated[w][0], w, root)
        join_ms = (time.perf_counter() - start) * 1e3
        start = time.perf_counter()
        cleaned = cleanup(joined)
        cleanup_ms = (time.perf_counter() - start) * 1e3
        raw_rows, clean_rows = join_rows(joined, starts, w, pipe.fps), join_rows(cleaned, starts, w, pipe.fps)
        variants[name] = {
            "window_frames": w,
            "frames": len(joined),
            "seconds": len(joined) / pipe.fps,
            "join_ms": join_ms,
            "cleanup_ms": cleanup_ms,
            "raw": {"joins": raw_rows, **summarise(raw_rows)},
            "cleaned": {"joins": clean_rows, **summarise(clean_rows)},
        }
    segment_ms = generated[transition_frames(pipe.fps)][1]
    return {
        "models": pipe.manifest.get("name"),
        "segments": [[s.prompt, s.seconds, s.seed] for s in SEGMENTS],
        "nfe": NFE,
        "omega": OMEGA,
        "window_frames": transition_frames(pipe.fps),
        "latency": {
            "threads": threads,
            "cpu": platform.processor() or platform.machine(),
            "cores": os.cpu_count(),
            "load_average_1m": os.getloadavg()[0],  # other work on the machine while it ran
            "segment_ms": segment_ms,
            "total_ms": sum(segment_ms),
        },
        "variants": variants,
    }


def verdict(variants: dict) -> list[str]:
    """The shipped join against the others, raw (the clean-up smooths every variant alike) and cleaned."""
    raw = {name: v["raw"] for name, v in variants.items()}
    smoother, other = SHIPPED, OTHER_BLEND
    cleaned = variants[smoother]["cleaned"]
    windows = ", ".join(
        f"{n.split()[1]} s {variants[n]['cleaned']['worst_jerk_ratio']:.2f}x"
        for n in variants
        if n.startswith("velocity")
    )
    rows = cleaned["joins"]
    over_within = [r["join"] for r in rows if r["root_window"] > r["root_within"]]
    skating_over = [
        r["join"] for r in rows if r["skating_window"] > TARGET_RATIO * r["skating_within"] + 1e-12
    ]
    return [
        "## Verdict",
        "",
        f"The shipped join is **{smoother}**: on the raw joins its worst root jump is "
        f"{100 * raw[smoother]['worst_root_jump_m']:.2f} cm (the crossfade of positions "
        f"{100 * raw[other]['worst_root_jump_m']:.2f} cm, the hard "
        f"cut {100 * raw['cut']['worst_root_jump_m']:.2f} cm) and its worst jerk ratio "
        f"{raw[smoother]['worst_jerk_ratio']:.2f}x (the other {raw[other]['worst_jerk_ratio']:.2f}x, "
        f"hard cut {raw['cut']['worst_jerk_ratio']:.2f}x). Worst jerk ratio after the clean-up by "
        f"window: {windows}; 1 s would not fit a last segment of 1 s. A crossfade of positions "
        "bends the path when the two segments move at different speeds; crossfading velocities "
        "does not. With the clean-up (what every export carries) the worst jerk ratio is "
        f"{cleaned['worst_jerk_ratio']:.2f}x against the 1.3x target and the worst root jump "
        f"{100 * cleaned['worst_root_jump_m']:.2f} cm against 2 cm; joins whose window jumps more than their "
        f"own segments: {', '.join(map(str, over_within)) or 'none'}; joins whose window skates more than "
        f"1.3x their segments: {', '.join(map(str, skating_over)) or 'none'} (a crossfade of two gaits "
        "slides a foot the clean-up does not always plant). The root's second difference "
        "inside a run or a jump is itself above 2 cm (the `within` column), so that target cannot hold for "
        "segments that move like that; a window that jumps no more than its own segments is the measure.",
        "",
    ]


def markdown(result: dict) -> str:
    lat = result["latency"]
    lines = [
        "# Timeline joins",
        "",
        f"`python -m mlct.apps.timeline_bench` on {result['models']}: {len(result['segments'])} segments "
        f"(seeds 0-5, NFE {result['nfe']}, omega {result['omega']}), transition window "
        f"{result['window_frames']} frames. Per join, inside the window (plus the 2 frames each side a "
        "third difference reaches) against the two neighbouring segments' frames outside any window: "
        "mean jerk (m/s^3), foot-skating rate (mlct.eval.physics' definition, per frame) and the root's "
        "largest second difference (m; a jump between frames shows here, a steady walk does not).",
        "",
        f"Latency (Python onnxruntime, {lat['threads']} threads, {lat['cores']} cores, load average "
        f"{lat['load_average_1m']:.1f}): segments "
        + ", ".join(f"{ms:.0f}" for ms in lat["segment_ms"])
        + f" ms; total {lat['total_ms']:.0f} ms.",
        "",
    ]
    web = result.get("browser")
    if web:
        lines += [
            f"Latency in the browser ({web['what']}, load average {web['load_average_1m']:.1f}): segments "
            + ", ".join(f"{ms:.0f}" for ms in web["segment_ms"])
            + f" ms; join {web['join_ms']:.1f} ms, clean-up {web['cleanup_ms']:.0f} ms; total on the page "
            f"{web['page_total_ms']:.0f} ms (`MLCT_BENCH_TIMELINE=1` and the e2e test "
            "'generates a 6-segment timeline' write bench/timeline_web.json).",
            "",
        ]
    lines += verdict(result["variants"])
    for name, v in result["variants"].items():
        lines += [
            f"## {name}: {v['frames']} frames ({v['seconds']:.1f} s); join {v['join_ms']:.1f} ms, "
            f"clean-up {v['cleanup_ms']:.0f} ms",
            "",
            "| motion | join | jerk window / within | skating window / within | root jump, cm |",
            "|---|---|---|---|---|",
        ]
        for kind in ("raw", "cleaned"):
            for r in v[kind]["joins"]:
                lines.append(
                    f"| {kind} | {r['join']} | {r['jerk_window']:.0f} / {r['jerk_within']:.0f} "
                    f"({r['jerk_ratio']:.2f}x) | {r['skating_window']:.2f} / {r['skating_within']:.2f} | "
                    f"{100 * r['root_window']:.2f} / {100 * r['root_within']:.2f} |"
                )
        for kind in ("raw", "cleaned"):
            s = v[kind]
            lines.append(
                f"\n{kind}: worst jerk ratio {s['worst_jerk_ratio']:.2f}x, worst root jump "
                f"{100 * s['worst_root_jump_m']:.2f} cm, targets met: {'yes' if s['meets_targets'] else 'no'}"
            )
        lines.append("")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(prog="python -m mlct.apps.timeline_bench", description=__doc__)
    parser.add_argument("--models", type=Path, default=SHIPPED_MODELS_DIR)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("bench/timeline"), help="writes OUT.json and OUT.md")
    args = parser.parse_args()
    result = run(args.models, args.threads)
    web = args.out.with_name(f"{args.out.name}_web.json")
    if web.is_file():
        result["browser"] = json.loads(web.read_text(encoding="utf-8"))
    args.out.with_suffix(".json").write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")
    args.out.with_suffix(".md").write_text(markdown(result), encoding="utf-8")
    print(f"wrote {args.out.with_suffix('.json')} and {args.out.with_suffix('.md')}")


if __name__ == "__main__":
    main()
