"""The manifest's quality per NFE and ω: copied from bench/pairs.json only for the files it measured."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest
from test_onnx_pipeline import REAL_MODELS, build_fixture_models

from mlct.apps.gradio_app import quality_markdown
from mlct.inference.onnx_pipeline import load_manifest, models_fingerprint
from mlct_export.quality import QUALITY_KEY, quality_entry, refresh_quality

REPO = Path(__file__).resolve().parents[2]


def _summary(nfe: int, omega: float, share: float) -> dict:
    pairs = {"walk/tired": {"hits": 3, "n": 4, "share": 0.75, "ci": [0.3, 0.95]},
             "bow/old": {"hits": 4, "n": 4, "share": 1.0, "ci": [0.51, 1.0]}}
    return {"pairs": pairs, "overall": {"share": share, "ci": [share - 0.05, share + 0.04], "n": 8},
            "variety": 0.1 + nfe / 100, "nfe": nfe, "omega": omega}


def _pairs_result(fingerprint: dict) -> dict:
    row = {f"nfe{n}_omega4": _summary(n, 4.0, 0.80 + n / 100) for n in (1, 2, 4, 8)}
    row |= {f"nfe2_omega{w:g}": _summary(2, w, 0.70 + w / 100) for w in (0.0, 2.0, 8.0)}
    return {
        "header": {"command": "mlct bench pairs", "date": "2026-12-25T13:52:35+00:00"},
        "config": {"seeds": 4, "nfe": 2, "omega": 4.0},
        "rows": {"public/models": row},
        "fingerprints": {"public/models": fingerprint},
    }


def test_the_entry_lists_both_sweeps_in_order_with_their_intervals(tmp_path: Path) -> None:
    manifest = load_manifest(build_fixture_models(tmp_path / "models"))
    entry = quality_entry(_pairs_result(models_fingerprint(manifest)), manifest)
    assert [p["nfe"] for p in entry["nfe_sweep"]["points"]] == [1, 2, 4, 8]
    assert [p["omega"] for p in entry["omega_sweep"]["points"]] == [0.0, 2.0, 4.0, 8.0]
    assert entry["nfe_sweep"]["points"][2] == {"nfe": 4, "share": 0.84, "ci": [0.79, 0.88], "variety": 0.14}
    assert entry["omega_sweep"]["points"][0]["share"] == 0.7
    assert (entry["pairs"], entry["seeds"], entry["date"]) == (2, 4, "2026-12-25")


def test_a_row_measured_on_other_files_or_another_label_table_is_refused(tmp_path: Path) -> None:
    manifest = load_manifest(build_fixture_models(tmp_path / "models"))
    fingerprint = models_fingerprint(manifest)
    for key in ("denoiser", "understanding"):
        other = fingerprint | {key: "0" * 64}
        with pytest.raises(ValueError, match=r"no row of the pairs bench was measured on these model files"):
            quality_entry(_pairs_result(other), manifest)
    relabelled = copy.deepcopy(manifest) | {"understanding": {"actions": ["walk"]}}
    assert models_fingerprint(relabelled)["understanding"] != fingerprint["understanding"]


def test_refresh_writes_the_entry_and_removes_a_stale_one(tmp_path: Path) -> None:
    models = build_fixture_models(tmp_path / "models")
    manifest = load_manifest(models)
    pairs = tmp_path / "pairs.json"
    pairs.write_text(json.dumps(_pairs_result(models_fingerprint(manifest))), encoding="utf-8")
    refresh_quality(models, pairs)
    assert load_manifest(models)[QUALITY_KEY]["nfe_sweep"]["omega"] == 4.0
    pairs.write_text(json.dumps(_pairs_result(models_fingerprint(manifest) | {"decoder": "f" * 64})))
    with pytest.raises(ValueError, match="no row"):
        refresh_quality(models, pairs)
    after = load_manifest(models)
    assert QUALITY_KEY not in after
    assert after["models"] == manifest["models"]  # every other key kept
    with pytest.raises(ValueError, match=r"missing\.json is missing: run `mlct bench pairs` first"):
        refresh_quality(models, tmp_path / "missing.json")


def test_the_shipped_quality_is_what_bench_pairs_measured_on_the_shipped_files() -> None:
    if not (REAL_MODELS / "manifest.json").is_file():
        pytest.skip("public/models has no exported models yet")
    manifest = load_manifest(REAL_MODELS)
    if QUALITY_KEY not in manifest:
        pytest.skip("the shipped manifest has no quality entry")
    pairs = json.loads((REPO / "bench" / "pairs.json").read_text(encoding="utf-8"))
    assert manifest[QUALITY_KEY] == quality_entry(pairs, manifest)


def test_gradio_shows_each_setting_with_its_interval() -> None:
    entry = {
        "command": "mlct bench pairs", "date": "2026-12-25", "pairs": 197, "seeds": 4,
        "nfe_sweep": {"omega": 4.0, "points": [{"nfe": 1, "share": 0.915, "ci": [0.88, 0.94],
                                                "variety": 0.161}]},
        "omega_sweep": {"nfe": 2, "points": [{"omega": 0.0, "share": 0.9, "ci": [0.86, 0.93],
                                               "variety": 0.2}]},
    }
    text = quality_markdown(entry)
    assert "| 1 | 91.5% [88.0–94.0] | 0.161 |" in text
    assert "| 0 | 90.0% [86.0–93.0] | 0.200 |" in text
    assert "197 (action, style) pairs × 4 seeds" in text
    assert quality_markdown(None).startswith("No quality measured for these model files")
