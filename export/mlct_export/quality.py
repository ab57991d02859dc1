"""The manifest's `quality` entry: what each NFE and each ω buys, as `mlct bench pairs` measured it.

The page draws it beside the latency it measures itself, so a user sees what a step costs and what
it gives. It is copied from bench/pairs.json only from a row measured on these very files (the
models' sha256 and the label table, inference.onnx_pipeline.models_fingerprint): a re-export or a
new label table drops it until the bench has measured the new folder.
"""

from __future__ import annotations

import json
from pathlib import Path

from mlct.inference.onnx_pipeline import load_manifest, models_fingerprint

QUALITY_KEY = "quality"
MEASURE = (
    "share of generated motions recognised as the asked action (the motion recogniser, fitted on "
    "real clips only), over every (action, style) pair of the label table, cleaned up"
)


def _point(summary: dict) -> dict:
    overall = summary["overall"]
    return {
        "share": round(overall["share"], 4),
        "ci": [round(x, 4) for x in overall["ci"]],
        "variety": round(summary["variety"], 4),
    }


def quality_entry(pairs: dict, manifest: dict) -> dict:
    """The entry for `manifest` from a pairs bench result; ValueError when no row measured these files."""
    fingerprint = models_fingerprint(manifest)
    rows = [name for name, fp in pairs.get("fingerprints", {}).items() if fp == fingerprint]
    if not rows:
        raise ValueError(
            "no row of the pairs bench was measured on these model files and label table: "
            "run `mlct bench pairs --models <folder>`, then `mlct export --only quality`"
        )
    row, cfg = pairs["rows"][rows[0]], pairs["config"]
    nfe_sweep = sorted((s for s in row.values() if s["omega"] == cfg["omega"]), key=lambda s: s["nfe"])
    omega_sweep = sorted((s for s in row.values() if s["nfe"] == cfg["nfe"]), key=lambda s: s["omega"])
    return {
        "measure": MEASURE,
        "command": pairs["header"]["command"],
        "date": pairs["header"]["date"][:10],
        "pairs": len(nfe_sweep[0]["pairs"]),
        "seeds": cfg["seeds"],
        "nfe_sweep": {"omega": cfg["omega"], "points": [{"nfe": s["nfe"]} | _point(s) for s in nfe_sweep]},
        "omega_sweep": {
            "nfe": cfg["nfe"], "points": [{"omega": s["omega"]} | _point(s) for s in omega_sweep]
        },
    }


def refresh_quality(models_dir: Path, pairs_json: Path) -> dict:
    """Rewrites models_dir/manifest.json with its `quality` entry from pairs_json, other keys kept.
    Where the bench did not measure these files, a stale entry is removed and ValueError says why."""
    path = Path(models_dir) / "manifest.json"
    manifest = load_manifest(Path(models_dir))
    try:
        if not Path(pairs_json).is_file():
            raise ValueError(f"{pairs_json} is missing: run `mlct bench pairs` first")
        entry = quality_entry(json.loads(Path(pairs_json).read_text(encoding="utf-8")), manifest)
    except ValueError:
        if manifest.pop(QUALITY_KEY, None) is not None:
            path.write_text(json.dumps(manifest, indent=2) + "\n", encoding="utf-8")
        raise
    manifest[QUALITY_KEY] = entry
    path.write_text(json.dumps(manifest, indent=2) + "\n", encoding="utf-8")
    return entry
