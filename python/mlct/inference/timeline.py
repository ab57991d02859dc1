"""A timeline of prompts joined into one motion (pure numpy, float64, no I/O).

Each segment is generated on its own (its prompt, seed, NFE, omega) and, except the last, a
transition window longer than asked. Segment k+1 is then aligned to where segment k is at the
start of that window: rotated about Y so its heading continues, translated in x/z so its root
starts there. Over the window the two overlap and pass one into the other with a smoothstep:
root-relative poses and root height are crossfaded, and the root's x/z follows the crossfaded
*velocity* (integrated from the window's start), so the path bends without the bump a crossfade of
positions adds when the two segments walk at different speeds (bench/timeline.md measures both).
After the window the segment goes on from where the integrated root ended.

The clean-up that follows (mlct.inference.cleanup) is told the feet's contacts inside each window:
a foot is planted where either segment, on its own, has it in contact there (window_contacts). A
crossfade of a planted foot with a swinging one slides it; detected on the joined motion such a
foot is too fast to count as planted, so it skated (bench/timeline.md measures both).

web/src/motion/timeline.ts is the TypeScript twin; tests/vectors/timeline.json holds both to 1e-6 m.
`python -m mlct_export.make_vectors` (and `mlct export`) rewrites the vectors from the shipped models.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from mlct.inference.cleanup import DEFAULT, LEGS, CleanupConfig, cleanup, detect_contacts

FPS = 20.0
MAX_TOTAL_S = 60.0
SEGMENT_SECONDS = (1.0, 9.8)
# the window: bench/timeline.md measures 0.5, 0.75 and 1 s; 1 s would not fit a last segment of 1 s
TRANSITION_S = 0.75
L_HIP, R_HIP, L_SHOULDER, R_SHOULDER = 1, 2, 16, 17
RootBlend = Literal["velocity", "position"]


@dataclass(frozen=True)
class Segment:
    prompt: str
    seconds: float
    seed: int | None = None
    nfe: int | None = None
    omega: float | None = None


def transition_frames(fps: float = FPS, seconds: float = TRANSITION_S) -> int:
    return int(round(seconds * fps))


def check_segments(segments: Sequence[Segment]) -> None:
    """ValueError naming the first segment out of range, or the total over 60 s."""
    if not segments:
        raise ValueError("the timeline has no segments; give at least one `prompt | seconds`")
    lo, hi = SEGMENT_SECONDS
    for k, s in enumerate(segments, 1):
        if not (lo <= s.seconds <= hi):
            raise ValueError(
                f"segment {k} ({s.prompt!r}): seconds must be in [{lo}, {hi}], got {s.seconds:g}"
            )
    total = sum(s.seconds for s in segments)
    if total > MAX_TOTAL_S + 1e-9:
        raise ValueError(
            f"the timeline lasts {total:g} s; at most {MAX_TOTAL_S:g} s: shorten or drop a segment"
        )


def generation_seconds(segments: Sequence[Segment], fps: float = FPS) -> list[float]:
    """Seconds to generate per segment: all but the last carry the transition window too
    (capped at the model's longest motion, where the window then eats into the segment)."""
    extra = transition_frames(fps) / fps
    last = len(segments) - 1
    return [
        s.seconds if k == last else min(s.seconds + extra, SEGMENT_SECONDS[1]) for k, s in enumerate(segments)
    ]


def smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def crossfade_weights(window: int) -> np.ndarray:
    """(window,) weights of the incoming segment, strictly inside (0, 1): neither end repeats a frame."""
    return smoothstep((np.arange(window) + 1.0) / (window + 1.0))


def heading(frame: np.ndarray) -> float:
    """Facing angle about Y (radians, atan2(x, z) of the forward vector) from hips and shoulders."""
    across = frame[R_HIP] - frame[L_HIP] + frame[R_SHOULDER] - frame[L_SHOULDER]
    forward = np.cross([0.0, 1.0, 0.0], across)  # as HumanML3D faces its motions
    return float(np.arctan2(forward[0], forward[2]))


def rotate_y(points: np.ndarray, angle: float) -> np.ndarray:
    """Rotation about Y by angle, so that heading() grows by angle."""
    c, s = np.cos(angle), np.sin(angle)
    out = points.copy()
    out[..., 0] = c * points[..., 0] + s * points[..., 2]
    out[..., 2] = -s * points[..., 0] + c * points[..., 2]
    return out


def align(segment: np.ndarray, anchor: np.ndarray) -> np.ndarray:
    """segment (T, J, 3) turned and moved so that its first frame faces and stands (x/z) as anchor (J, 3)."""
    turned = rotate_y(segment - segment[0, 0] * [1.0, 0.0, 1.0], heading(anchor) - heading(segment[0]))
    return turned + anchor[0] * [1.0, 0.0, 1.0]


def blend_window(
    before: np.ndarray, after: np.ndarray, weights: np.ndarray, root: RootBlend = "velocity"
) -> np.ndarray:
    """The window's frames: before and after (W, J, 3), both starting at the same root x/z."""
    w = weights[:, None, None]
    root_a, root_b = before[:, :1], after[:, :1]
    pose = (1.0 - w) * (before - root_a) + w * (after - root_b)
    if root == "position":
        return pose + (1.0 - w) * root_a + w * root_b
    path = (1.0 - w) * root_a + w * root_b  # height (y) as a crossfade of positions
    step = (
        np.diff(np.concatenate([root_a[:1], root_a]), axis=0),
        np.diff(np.concatenate([root_b[:1], root_b]), axis=0),
    )
    velocity = (1.0 - w) * step[0] + w * step[1]
    planar = root_a[0] + np.cumsum(velocity, axis=0)
    path[..., 0], path[..., 2] = planar[..., 0], planar[..., 2]
    return pose + path


def join_two(
    joined: np.ndarray, segment: np.ndarray, window: int, root: RootBlend = "velocity"
) -> np.ndarray:
    """joined (Ta, J, 3) + segment (Tb, J, 3), overlapping on joined's last `window` frames."""
    if window <= 0:
        return np.concatenate([joined, align(segment, joined[-1])[1:]])
    if len(joined) <= window or len(segment) <= window:
        raise ValueError(
            f"a segment of {min(len(joined), len(segment))} frames cannot overlap {window} frames"
        )
    start = len(joined) - window
    after = align(segment, joined[start])
    blended = blend_window(joined[start:], after[:window], crossfade_weights(window), root)
    # the rest of the segment goes on from where the window's root ended
    offset = (blended[-1, 0] - after[window - 1, 0]) * [1.0, 0.0, 1.0]
    return np.concatenate([joined[:start], blended, after[window:] + offset])


def join_segments(
    segments: Sequence[np.ndarray], window: int, root: RootBlend = "velocity"
) -> tuple[np.ndarray, list[int]]:
    """((T, J, 3) joined motion, start frame of each segment in it). The first segment is kept as it is."""
    if not segments:
        raise ValueError("nothing to join: no segments")
    joined = np.asarray(segments[0], dtype=np.float64)
    starts = [0]
    for segment in segments[1:]:
        starts.append(len(joined) - max(window, 0))
        joined = join_two(joined, np.asarray(segment, dtype=np.float64), window, root)
    return joined, starts


# Frames by which every told contact run in a window is widened each side. The two segments' steps do
# not line up in a window, so the frame before or after either one's contact is a foot landing or
# lifting off, crossfaded low and fast: planting it a frame longer holds it. Measured on 27 joins
# (bench/timeline.md's timelines) 21 met both 1.3x targets against 19 without, and on 17 fresh ones,
# written before they were measured, 10 against 9 (docs/TIMELINE.md).
CONTACT_GROW_FRAMES = 1


def window_contacts(
    segments: Sequence[np.ndarray], starts: Sequence[int], window: int, config: CleanupConfig = DEFAULT
) -> np.ndarray:
    """(T, 2) int8 for the joined motion, left and right ankle: inside each transition window 1 where
    the outgoing or the incoming segment has the foot in contact there (each segment's contacts
    detected on it alone, as the clean-up detects them), widened by CONTACT_GROW_FRAMES, else 0; -1
    outside the windows (the clean-up detects those). join_segments' segments and starts; T = its
    joined length."""
    total = starts[-1] + len(segments[-1])
    given = np.full((total, len(LEGS)), -1, dtype=np.int8)
    if window <= 0 or len(segments) < 2:
        return given
    own = [
        np.stack([detect_contacts(np.asarray(s, dtype=np.float64)[:, leg[2]], config) for leg in LEGS], 1)
        for s in segments
    ]
    for k in range(1, len(segments)):
        start = starts[k]
        tail = start - starts[k - 1]  # the window's first frame in the outgoing segment
        told = own[k - 1][tail : tail + window] | own[k][:window]
        given[start : start + window] = grow_runs(told, CONTACT_GROW_FRAMES)
    return given


def grow_runs(contact: np.ndarray, frames: int) -> np.ndarray:
    """(W, 2) bool with every run of each column widened by `frames` each side, within W."""
    out = contact.copy()
    for d in range(1, min(frames, len(contact) - 1) + 1):
        out[d:] |= contact[:-d]
        out[:-d] |= contact[d:]
    return out


# ---------------------------------------------------------------- shared test vectors
VECTOR_SEGMENTS = (
    Segment("a person walks forward", 2.0, 0),
    Segment("a person turns around", 1.5, 1),
    Segment("a person waves the right hand", 1.0, 2),
)
VECTOR_DECIMALS = 5  # inputs rounded so that both languages read the same float64 values


def vector_payload(parts: Sequence[np.ndarray], window: int) -> dict:
    cases = [np.round(np.asarray(p, dtype=np.float64), VECTOR_DECIMALS) for p in parts]
    joined, starts = join_segments(cases, window)
    given = window_contacts(cases, starts, window)
    return {
        "window": window,
        "tolerance_m": 1e-6,
        "segments": [{"frames": len(c), "joints": c.reshape(-1).tolist()} for c in cases],
        "joined": {
            "frames": len(joined),
            "starts": starts,
            "joints": np.round(joined, 9).reshape(-1).tolist(),
            "window_contacts": given.T.tolist(),
            "cleaned": np.round(cleanup(joined, given=given), 9).reshape(-1).tolist(),
        },
    }
