"""`mlct bench timeline`: bench/timeline.{json,md}, the joins of a long timeline.

Six segments from the shipped ONNX models at NFE 2 (or those of `--timeline FILE`) are joined
several ways (the shipped velocity blend over windows of 0.5, 0.75 and 1 s, a crossfade of
positions, and a hard cut that only aligns), each raw and after the clean-up; the clean-up is told
the feet's contacts inside the windows (mlct.inference.timeline.window_contacts) or, as before,
detects them on the joined motion. Per join it compares, inside the transition window, the jerk
and the foot-skating rate with the same measures over the two neighbouring segments' own frames,
plus the root's largest step between frames and its largest jump: the part of a step that the
neighbouring steps do not predict (a discontinuity; a walk, a run or a turn have none).
Latency is per segment (text encoding included) and in total, onnxruntime on the CPU with the
threads asked for.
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
from mlct.inference.timeline import (
    TRANSITION_S,
    Segment,
    join_segments,
    transition_frames,
    window_contacts,
)

# the longest six segments whose windows all fit the model's 9.8 s at the shipped 0.75 s
SEGMENTS = (
    Segment("a person walks forward", 9.05, 0),
    Segment("a person turns around and walks back", 9.05, 1),
    Segment("a person waves the right hand", 9.05, 2),
    Segment("a person jumps forward", 9.05, 3),
    Segment("a person runs forward", 9.05, 4),
    Segment("a person bows", 9.8, 5),
)
# Held-out timelines: the shipped join was chosen on SEGMENTS; these check it on other seeds and prompts.
CHECK_TIMELINES = {
    "the six, seeds 6-11": tuple(Segment(s.prompt, s.seconds, k + 6) for k, s in enumerate(SEGMENTS)),
    "the six, seeds 20-25": tuple(Segment(s.prompt, s.seconds, k + 20) for k, s in enumerate(SEGMENTS)),
    "seven of 4 s": tuple(
        Segment(p, 4.0, seed)
        for seed, p in enumerate(
            ("a person walks slowly", "a person jogs in place", "a person kicks with the right leg",
             "a person walks in a circle", "a person sits down", "a person dances", "a person walks forward"),
            1,
        )
    ),
    "seven of 3 s": tuple(
        Segment(p, 3.0, seed)
        for seed, p in enumerate(
            ("a person runs forward", "a person stops and waves", "a person walks backwards",
             "a person jumps up", "a person turns left", "a person walks forward", "a person crouches"),
            11,
        )
    ),
    # Written before the window contacts' widening (timeline.CONTACT_GROW_FRAMES) was measured on
    # them, which the timelines above helped choose: measured once for that choice, then kept.
    "fresh: the six, seeds 40-45": tuple(
        Segment(s.prompt, s.seconds, k + 40) for k, s in enumerate(SEGMENTS)
    ),
    "fresh: six of 6 s": tuple(
        Segment(p, 6.0, seed)
        for seed, p in enumerate(
            ("a person walks backward", "a person waves both hands", "a person jogs forward",
             "a person turns to the left", "a person raises both arms", "a person walks forward"),
            50,
        )
    ),
    "fresh: eight of 5 s": tuple(
        Segment(p, 5.0, seed)
        for seed, p in enumerate(
            ("a person walks to the right", "a person punches", "a person steps back", "a person bows",
             "a person walks forward happily", "a person jumps in place", "a person waves the left hand",
             "a person walks slowly"),
            70,
        )
    ),
}
NFE, OMEGA = BENCH_NFE, BENCH_OMEGA
# name: (root blend, window in seconds (0 = a hard cut), the clean-up told the windows' contacts)
SHIPPED = "velocity 0.75 s, window contacts (shipped)"
DETECTED = "velocity 0.75 s, contacts detected"
OTHER_BLEND = "position 0.75 s, window contacts"
VARIANTS = {
    SHIPPED: ("velocity", TRANSITION_S, True),
    DETECTED: ("velocity", TRANSITION_S, False),
    "velocity 0.5 s, window contacts": ("velocity", 0.5, True),
    "velocity 1 s, window contacts": ("velocity", 1.0, True),
    OTHER_BLEND: ("position", TRANSITION_S, True),
    "cut": ("velocity", 0.0, False),
}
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


def root_step(joints: np.ndarray) -> np.ndarray:
    """(T,) metres the root moves from frame t to t + 1 (0 at the last frame)."""
    out = np.zeros(len(joints))
    out[:-1] = np.linalg.norm(np.diff(joints[:, 0], axis=0), axis=-1)
    return out


def root_jump(joints: np.ndarray) -> np.ndarray:
    """(T,) metres: at frame t, how far the root's step t -> t + 1 is from the mean of the steps
    before and after it, which is what a smooth path predicts. A teleport of d between two frames
    reads d there, a constant velocity or acceleration 0, a run's bounce its own size."""
    step = np.diff(joints[:, 0], axis=0)
    out = np.zeros(len(joints))
    out[1:-2] = np.linalg.norm(step[1:-1] - (step[:-2] + step[2:]) / 2.0, axis=-1)
    return out


def join_rows(joints: np.ndarray, starts: list[int], window: int, fps: float) -> list[dict]:
    """Per join: the window's measures against the neighbouring segments' frames outside any window."""
    measures = {
        "jerk": frame_jerk(joints, fps),
        "skating": frame_skating(joints, fps),
        "step": root_step(joints),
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
            peak = name in ("step", "root")  # the largest; jerk and skating: the mean
            row[f"{name}_window"] = float(np.nanmax(inside) if peak else np.nanmean(inside))
            row[f"{name}_within"] = float(np.nanmax(outside) if peak else np.nanmean(outside))
        within = row["jerk_within"]
        row["jerk_ratio"] = row["jerk_window"] / within if within > 0 else float("inf")
        rows.append(row)
    return rows


def generate_parts(
    pipe: OnnxPipeline, window: int, segments: tuple[Segment, ...] = SEGMENTS
) -> tuple[list[np.ndarray], list[float]]:
    """(each segment generated `window` frames longer but the last, capped at 9.8 s; its ms)."""
    parts, ms = [], []
    for k, segment in enumerate(segments):
        extra = 0.0 if k == len(segments) - 1 else window / pipe.fps
        seconds = min(segment.seconds + extra, float(pipe.controls["seconds"]["max"]))
        seed = k if segment.seed is None else segment.seed
        result = pipe.generate(segment.prompt, segment.nfe or NFE, segment.omega or OMEGA, seconds, seed)
        parts.append(result.joints)
        ms.append(result.timings.total_ms)
    return parts, ms


def skating_over(rows: list[dict]) -> list[int]:
    """The joins whose window skates more than TARGET_RATIO times their segments."""
    return [r["join"] for r in rows if r["skating_window"] > TARGET_RATIO * r["skating_within"] + 1e-12]


def summarise(rows: list[dict]) -> dict:
    worst_skate = max(r["skating_window"] - TARGET_RATIO * r["skating_within"] for r in rows)
    jerk_over = [r["join"] for r in rows if r["jerk_ratio"] > TARGET_RATIO]
    return {
        "worst_jerk_ratio": max(r["jerk_ratio"] for r in rows),
        "joins_jerk_over": jerk_over,
        "worst_skating_excess": worst_skate,  # <= 0: every window within 1.3x its segments
        "joins_skating_over": skating_over(rows),
        "worst_root_step_m": max(r["step_window"] for r in rows),
        "worst_root_jump_m": max(r["root_window"] for r in rows),
        "meets_targets": not jerk_over
        and worst_skate <= 1e-12
        and max(r["root_window"] for r in rows) <= TARGET_ROOT_JUMP_M,
    }


def run(models: Path, threads: int, segments: tuple[Segment, ...] = SEGMENTS, check: bool = True) -> dict:
    """Every variant on `segments`; with `check`, the shipped join and the one detecting contacts on
    the joined motion on CHECK_TIMELINES too."""
    if len(segments) < 2:
        raise ValueError(f"a timeline bench needs at least 2 segments to join, got {len(segments)}")
    pipe = OnnxPipeline(models, threads=threads)
    pipe.generate("", NFE, OMEGA, 1.0, 0)  # the first call allocates; no segment should pay for it
    generated: dict[int, tuple[list[np.ndarray], list[float]]] = {}
    variants = {}
    for name, (root, seconds, told) in VARIANTS.items():
        w = transition_frames(pipe.fps, seconds)
        if w not in generated:
            generated[w] = generate_parts(pipe, w, segments)
        if name != SHIPPED and min(len(p) for p in generated[w][0]) <= w:
            continue  # a window longer than a segment (1 s against a last segment of 1 s)
        start = time.perf_counter()
        joined, starts = join_segments(generated[w][0], w, root)
        given = window_contacts(generated[w][0], starts, w) if told else None
        join_ms = (time.perf_counter() - start) * 1e3
        start = time.perf_counter()
        cleaned = cleanup(joined, given=given)
        cleanup_ms = (time.perf_counter() - start) * 1e3
        raw_rows, clean_rows = join_rows(joined, starts, w, pipe.fps), join_rows(cleaned, starts, w, pipe.fps)
        variants[name] = {
            "window_frames": w,
            "window_contacts": told,
            "frames": len(joined),
            "seconds": len(joined) / pipe.fps,
            "join_ms": join_ms,
            "cleanup_ms": cleanup_ms,
            "raw": {"joins": raw_rows, **summarise(raw_rows)},
            "cleaned": {"joins": clean_rows, **summarise(clean_rows)},
        }
    segment_ms = generated[transition_frames(pipe.fps)][1]
    checks = {}
    if check:
        w = transition_frames(pipe.fps)
        for label, timeline in CHECK_TIMELINES.items():
            parts = generate_parts(pipe, w, timeline)[0]
            joined, starts = join_segments(parts, w)
            checks[label] = {}
            for name, given in ((SHIPPED, window_contacts(parts, starts, w)), (DETECTED, None)):
                rows = join_rows(cleanup(joined, given=given), starts, w, pipe.fps)
                checks[label][name] = {"joins": rows, **summarise(rows)}
    return {
        "models": pipe.manifest.get("name"),
        "segments": [[s.prompt, s.seconds, k if s.seed is None else s.seed] for k, s in enumerate(segments)],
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
        "held_out": checks,
    }


def _joins(numbers: list[int]) -> str:
    return ", ".join(map(str, numbers)) or "none"


def verdict(variants: dict) -> list[str]:
    """The shipped join against the others, raw (the clean-up smooths every variant alike) and cleaned."""
    raw = {name: v["raw"] for name, v in variants.items()}
    cleaned = variants[SHIPPED]["cleaned"]
    before = variants[DETECTED]["cleaned"]
    windows = ", ".join(
        f"{n.split()[1]} s {variants[n]['cleaned']['worst_jerk_ratio']:.2f}x"
        for n in variants
        if n.startswith("velocity") and variants[n]["window_contacts"]
    )
    missing = [n for n in VARIANTS if n not in variants]
    own_step = max(r["step_within"] for r in cleaned["joins"])
    rows = cleaned["joins"]
    over_within = [r["join"] for r in rows if r["root_window"] > r["root_within"]]
    return [
        "## Verdict",
        "",
        f"The shipped join is **{SHIPPED}**. On the raw joins the velocity blend's worst root jump is "
        f"{100 * raw[SHIPPED]['worst_root_jump_m']:.2f} cm (the crossfade of positions "
        f"{100 * raw[OTHER_BLEND]['worst_root_jump_m']:.2f} cm, the hard cut "
        f"{100 * raw['cut']['worst_root_jump_m']:.2f} cm) and its worst jerk ratio "
        f"{raw[SHIPPED]['worst_jerk_ratio']:.2f}x (the other {raw[OTHER_BLEND]['worst_jerk_ratio']:.2f}x, "
        f"hard cut {raw['cut']['worst_jerk_ratio']:.2f}x). Worst jerk ratio after the clean-up by window: "
        f"{windows}; 1 s would not fit a last segment of 1 s"
        + (f" (not measured here, a segment is too short: {', '.join(missing)})." if missing else "."),
        "",
        "Foot skating in the windows: told the contacts of both segments inside each window, the "
        f"clean-up leaves joins {_joins(cleaned['joins_skating_over'])} skating more than 1.3x their "
        "segments; detecting them on the joined motion instead, joins "
        f"{_joins(before['joins_skating_over'])} "
        "(a crossfade of a planted foot with a swinging one slides it too fast to be detected as planted). "
        f"Jerk: worst ratio {cleaned['worst_jerk_ratio']:.2f}x (detected: {before['worst_jerk_ratio']:.2f}x) "
        f"against 1.3x; joins over it: {_joins(cleaned['joins_jerk_over'])}.",
        "",
        "Root: a jump is a discontinuity, the part of a frame's step that the steps before and after "
        "it do not predict (`root jump`). Its worst in a window after the clean-up is "
        f"{100 * cleaned['worst_root_jump_m']:.2f} cm against the 2 cm target "
        f"({'met' if cleaned['worst_root_jump_m'] <= TARGET_ROOT_JUMP_M else 'missed'}); joins whose window "
        f"jumps more than their own segments: {_joins(over_within)}. The raw step between frames "
        f"(`root step`) reaches {100 * cleaned['worst_root_step_m']:.2f} cm in a window and "
        f"{100 * own_step:.2f} cm inside the segments themselves: that is their own speed, so 2 cm "
        "cannot bound the step itself; the earlier measure, the largest second difference, read a "
        "run's bounce as a jump too.",
        "",
        f"All targets met (jerk, skating, root jump) with the shipped join: "
        f"{'yes' if cleaned['meets_targets'] else 'no'}.",
        "",
    ]


def markdown(result: dict) -> str:
    lat = result["latency"]
    lines = [
        "# Timeline joins",
        "",
        f"`mlct bench timeline` on {result['models']}: {len(result['segments'])} segments "
        f"({', '.join(f'{p!r} {sec:g} s seed {seed}' for p, sec, seed in result['segments'])}; NFE "
        f"{result['nfe']}, omega {result['omega']}), transition window {result['window_frames']} frames. "
        "Per join, inside the window (plus the 2 frames each side a third difference reaches) against "
        "the two neighbouring segments' frames outside any window: mean jerk (m/s^3), foot-skating "
        "rate (mlct.eval.physics' definition, per frame), the root's largest step between two frames "
        "(cm) and its largest jump (cm): |step(t) - (step(t-1) + step(t+1)) / 2|, what the "
        "neighbouring steps do not predict.",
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
    checks = result.get("held_out") or {}
    if checks:
        lines += [
            "## Held-out timelines",
            "",
            "The window contacts were chosen on the six segments above; on other seeds and prompts "
            "(after the clean-up, joins over each 1.3x target of their jerk and skating, and the worst "
            "root jump):",
            "",
            "| timeline | joins | clean-up told | jerk over 1.3x | skating over 1.3x | worst root jump, cm |",
            "|---|---|---|---|---|---|",
        ]
        totals: dict[str, list[int]] = {}
        for label, by in checks.items():
            for name, s in by.items():
                joins = s["joins"]
                told = "window contacts" if name == SHIPPED else "contacts detected"
                t = totals.setdefault(told, [0, 0, 0, 0])
                both_met = sum(
                    r["join"] not in s["joins_jerk_over"] and r["join"] not in s["joins_skating_over"]
                    for r in joins
                )
                t[0] += len(joins)
                t[1] += len(s["joins_jerk_over"])
                t[2] += len(s["joins_skating_over"])
                t[3] += both_met
                lines.append(
                    f"| {label} | {len(joins)} | {told} | {_joins(s['joins_jerk_over'])} | "
                    f"{_joins(s['joins_skating_over'])} | {100 * s['worst_root_jump_m']:.2f} |"
                )
        lines.append("")
        lines += [
            f"{told}: of {t[0]} joins, {t[1]} over the jerk target, {t[2]} over the skating target, "
            f"{t[3]} meeting both."
            for told, t in totals.items()
        ]
        lines.append("")
    for name, v in result["variants"].items():
        lines += [
            f"## {name}: {v['frames']} frames ({v['seconds']:.1f} s); join {v['join_ms']:.1f} ms, "
            f"clean-up {v['cleanup_ms']:.0f} ms",
            "",
            "| motion | join | jerk window / within | skating window / within | root step, cm "
            "| root jump, cm |",
            "|---|---|---|---|---|---|",
        ]
        for kind in ("raw", "cleaned"):
            for r in v[kind]["joins"]:
                lines.append(
                    f"| {kind} | {r['join']} | {r['jerk_window']:.0f} / {r['jerk_within']:.0f} "
                    f"({r['jerk_ratio']:.2f}x) | {r['skating_window']:.2f} / {r['skating_within']:.2f} | "
                    f"{100 * r['step_window']:.2f} / {100 * r['step_within']:.2f} | "
                    f"{100 * r['root_window']:.2f} / {100 * r['root_within']:.2f} |"
                )
        for kind in ("raw", "cleaned"):
            s = v[kind]
            lines.append(
                f"\n{kind}: worst jerk ratio {s['worst_jerk_ratio']:.2f}x (over 1.3x: joins "
                f"{_joins(s['joins_jerk_over'])}), skating over 1.3x: joins "
                f"{_joins(s['joins_skating_over'])}, "
                f"worst root jump {100 * s['worst_root_jump_m']:.2f} cm, targets met: "
                f"{'yes' if s['meets_targets'] else 'no'}"
            )
        lines.append("")
    return "\n".join(lines) + "\n"


def write(result: dict, out: Path) -> list[Path]:
    """OUT.json and OUT.md, with OUT_web.json (the e2e's browser latency) copied in when present."""
    web = out.with_name(f"{out.name}_web.json")
    if web.is_file():
        result["browser"] = json.loads(web.read_text(encoding="utf-8"))
    out.parent.mkdir(parents=True, exist_ok=True)
    paths = [out.with_suffix(".json"), out.with_suffix(".md")]
    paths[0].write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")
    paths[1].write_text(markdown(result), encoding="utf-8")
    return paths


def run_args(args: argparse.Namespace) -> list[Path]:
    from mlct.apps.timeline_spec import read_timeline

    segments = SEGMENTS if args.timeline is None else tuple(read_timeline(args.timeline))
    # the held-out timelines check the default six's choice; a timeline of one's own is measured alone
    return write(run(args.models, args.threads, segments, check=args.timeline is None), args.out)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--models", type=Path, default=SHIPPED_MODELS_DIR)
    p.add_argument("--threads", type=int, default=2, help="onnxruntime threads")
    p.add_argument("--out", type=Path, default=Path("bench/timeline"), help="writes OUT.json and OUT.md")
    p.add_argument(
        "--timeline",
        type=Path,
        help="the segments to join, as `mlct generate --timeline` reads them (default: the six of "
        "bench/timeline.md); at least 2",
    )
