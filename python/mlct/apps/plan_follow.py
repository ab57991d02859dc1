"""What `mlct generate "PROMPT"` takes from the prompt's plan (mlct.inference.plan): a warning for
each segment the model cannot perform, and, for a prompt of several parts in sequence, the timeline
segments to generate and join (mlct.apps.timeline_run). Layers are not composed yet: a gesture
riding on a locomotion is named and left out, never silently."""

from __future__ import annotations

import json
from pathlib import Path

from mlct.inference.plan import lexicon_of, plan
from mlct.inference.plan_lexicon import read_lexicon
from mlct.inference.timeline import Segment


def plan_for(prompt: str, models: Path) -> dict | None:
    """The prompt's plan, or None when the models folder lists no plan lexicon (an older export; a
    missing or broken folder is left to the pipeline, whose error names what to do)."""
    path = models / "manifest.json"
    if not prompt.strip() or not path.is_file():
        return None
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(manifest, dict) or "plan" not in manifest:
        return None
    return plan(prompt, lexicon_of(read_lexicon(models)))


def plan_warnings(planned: dict) -> list[str]:
    """One line per segment the model cannot perform, and per layer left out."""
    out = []
    for s in planned["segments"]:
        if not s["known"] and s["unknown"]:
            out.append(
                f"warning: not in the model's vocabulary: {', '.join(s['unknown'])} (\"{s['text']}\"); "
                f"it makes the nearest known action instead: {s['action']}"
            )
        elif s["layer"] != "whole":
            out.append(
                f"warning: \"{s['text']}\" ({s['action']} on the {s['layer'].replace('_', ' ')}) at the same "
                "time as a locomotion is not composed yet: only the locomotion is generated"
            )
    return out


def timeline_segments(planned: dict) -> list[Segment]:
    """The plan's whole-body segments as timeline segments (its own seconds; layers left out)."""
    return [Segment(s["text"], s["seconds"]) for s in planned["segments"] if s["layer"] == "whole"]
