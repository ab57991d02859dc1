"""The README and docs/ as a reference: every relative link resolves (the file exists, and a #fragment
names a heading of the page it points at, as GitHub makes anchors: lower case, punctuation dropped,
spaces as -), and every page is short enough to read (experiments go to RESULTS.md and HISTORY.md)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
FENCE = re.compile(r"^```.*?^```", re.MULTILINE | re.DOTALL)
MOST_LINES = {"README.md": 150, "TEXT.md": 150}
MOST_LINES_OF_A_PAGE = 250
HEADING = re.compile(r"^#{1,6}\s+(.+?)\s*$", re.MULTILINE)


def anchor(heading: str) -> str:
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # a link in a heading keeps its text
    text = re.sub(r"[^\w\- ]", "", text.lower())
    return text.replace(" ", "-")


def anchors(page: Path) -> set[str]:
    return {anchor(h) for h in HEADING.findall(FENCE.sub("", page.read_text(encoding="utf-8")))}


def broken_links(page: Path) -> list[str]:
    broken = []
    for target in LINK.findall(FENCE.sub("", page.read_text(encoding="utf-8"))):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # https:, mailto:, ...
            continue
        path, _, fragment = target.partition("#")
        dest = (page.parent / path).resolve() if path else page
        if not dest.exists():
            broken.append(f"{target} (no such file)")
        elif fragment and dest.suffix == ".md" and fragment not in anchors(dest):
            broken.append(f"{target} (no heading #{fragment} in {dest.name})")
    return broken


def test_anchors_follow_github():
    assert anchor("Sampler steps: why more NFE does not help") == "sampler-steps-why-more-nfe-does-not-help"
    assert anchor("Quality (`mlct bench quality` → [bench/quality.md](../bench/quality.md))") == (
        "quality-mlct-bench-quality--benchqualitymd"
    )


def test_a_missing_file_and_a_missing_heading_are_found(tmp_path: Path):
    (tmp_path / "other.md").write_text("# Other page\n\n## A section\n")
    page = tmp_path / "page.md"
    page.write_text(
        "[ok](other.md#a-section) [gone](gone.md) [no](other.md#nothing) [web](https://x.org/y) "
        "![img](other.md)\n```sh\n[in code](not-a-link.md)\n```\n"
    )
    assert broken_links(page) == [
        "gone.md (no such file)",
        "other.md#nothing (no heading #nothing in other.md)",
    ]


@pytest.mark.parametrize("page", PAGES, ids=[p.name for p in PAGES])
def test_every_relative_link_resolves(page: Path):
    assert broken_links(page) == []


@pytest.mark.parametrize("page", PAGES, ids=[p.name for p in PAGES])
def test_every_page_is_short(page: Path):
    most = MOST_LINES.get(page.name, MOST_LINES_OF_A_PAGE)
    lines = len(page.read_text(encoding="utf-8").splitlines())
    assert lines <= most, f"{page.name} has {lines} lines, at most {most}"
