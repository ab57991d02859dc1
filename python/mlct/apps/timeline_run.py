"""A timeline generated through OnnxPipeline: each segment with its own controls (or the given
defaults), joined by mlct.inference.timeline, then cleaned up once as a whole (unless asked not to),
told the feet's contacts inside the transition windows (timeline.window_contacts)."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from mlct.inference.cleanup import cleanup
from mlct.inference.onnx_pipeline import OnnxPipeline
from mlct.inference.timeline import (
    Segment,
    check_segments,
    generation_seconds,
    join_segments,
    transition_frames,
    window_contacts,
)


@dataclass(frozen=True)
class TimelineResult:
    joints: np.ndarray  # (T, 22, 3): joined, and cleaned when `cleaned`
    starts: list[int]  # frame where each segment's transition window begins
    segment_ms: list[float]  # each segment's generation, text encoding included
    join_ms: float
    cleanup_ms: float | None
    cleaned: bool
    truncated: list[bool]

    @property
    def total_ms(self) -> float:
        return sum(self.segment_ms) + self.join_ms + (self.cleanup_ms or 0.0)


def segment_controls(pipe: OnnxPipeline, segment: Segment, defaults: dict[str, object]) -> tuple:
    """(nfe, omega, seed): the segment's own, else the defaults given, else the manifest's."""
    pick = {
        name: getattr(segment, name) if getattr(segment, name) is not None else defaults.get(name)
        for name in ("nfe", "omega", "seed")
    }
    return tuple(
        pipe.controls[n]["default"] if pick[n] is None else pick[n] for n in ("nfe", "omega", "seed")
    )


def generate_timeline(
    pipe: OnnxPipeline,
    segments: Sequence[Segment],
    defaults: dict[str, object] | None = None,
    clean: bool = True,
) -> TimelineResult:
    check_segments(segments)
    parts, segment_ms, truncated = [], [], []
    for segment, seconds in zip(segments, generation_seconds(segments, pipe.fps), strict=True):
        nfe, omega, seed = segment_controls(pipe, segment, defaults or {})
        result = pipe.generate(segment.prompt, nfe, omega, seconds, seed)
        parts.append(result.joints)
        segment_ms.append(result.timings.total_ms)
        truncated.append(result.truncated)
    start = time.perf_counter()
    window = transition_frames(pipe.fps)
    joints, starts = join_segments(parts, window)
    join_ms = (time.perf_counter() - start) * 1e3
    cleanup_ms = None
    if clean:
        start = time.perf_counter()
        joints = cleanup(joints, given=window_contacts(parts, starts, window))
        cleanup_ms = (time.perf_counter() - start) * 1e3
    return TimelineResult(joints, starts, segment_ms, join_ms, cleanup_ms, clean, truncated)
