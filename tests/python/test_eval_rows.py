"""bench/quality.* against rows.py: the committed bench speaks of the rows the code defines.

`mlct bench --only` keeps the previous entry of every row it leaves out, key and label included, so a
row renamed in rows.py but not in bench/quality.json would be reported under its old name forever.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mlct.eval.quality_report import write_quality_markdown
from mlct.eval.report import stamp_header
from mlct.eval.rows import default_rows

BENCH = Path(__file__).resolve().parents[2] / "bench"


@pytest.fixture(scope="module")
def payload() -> dict:
    return json.loads((BENCH / "quality.json").read_text(encoding="utf-8"))


def test_row_keys_are_unique():
    keys = [row.key for row in default_rows()]
    assert len(keys) == len(set(keys))


def test_quality_json_holds_the_rows_of_rows_py_in_order(payload: dict):
    expected = [(r.key, r.label, r.group, r.run) for r in default_rows()]
    stored = [(r["key"], r["label"], r["group"], r.get("run")) for r in payload["rows"]]
    assert stored == expected


def test_measured_rows_keep_their_nfe_and_omega(payload: dict):
    by_key = {r.key: r for r in default_rows()}
    for entry in payload["rows"]:
        if entry.get("status") == "ok":
            row = by_key[entry["key"]]
            assert (entry["nfe"], entry["omega"]) == (row.nfe, row.omega), entry["key"]


def test_same_as_names_a_measured_row_of_the_same_settings(payload: dict):
    entries = {e["key"]: e for e in payload["rows"]}
    shared = [e for e in payload["rows"] if "same_as" in e]
    assert shared, "the omega 4 row is the NFE 2 row: at least one same_as is expected"
    for entry in shared:
        source = entries[entry["same_as"]]
        assert source["status"] == "ok" and "same_as" not in source
        assert (source["run_dir"], source["nfe"], source["omega"]) == (
            entry["run_dir"],
            entry["nfe"],
            entry["omega"],
        )


def test_quality_md_is_what_the_report_writes_from_quality_json(payload: dict, tmp_path: Path):
    written = write_quality_markdown(payload, tmp_path / "quality.md")
    stamp_header([written], payload["header"])  # as `mlct bench quality` does after writing it
    assert written.read_text(encoding="utf-8") == (BENCH / "quality.md").read_text(encoding="utf-8")
