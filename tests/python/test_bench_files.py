"""Every result in bench/ starts with the shared header (command, commit, date, machine, load), and its
command is one that rewrites it: an `mlct` command this CLI parses, or an npm/node one that exists."""

from __future__ import annotations

import json
import re
import shlex
from pathlib import Path

import pytest

from mlct.cli import build_parser
from mlct.eval.report import HEADER_KEYS, bench_header, header_markdown, stamp_header

ROOT = Path(__file__).resolve().parents[2]
BENCH = ROOT / "bench"
# bench/ files that are inputs, not results: the web benchmark copies these notes into bench/web.md
INPUTS = {"web_ideas.md"}
RESULTS = sorted(p for p in BENCH.glob("*.*") if p.suffix in (".json", ".md") and p.name not in INPUTS)
MD_HEADER = re.compile(r"^> command `(.+?)` · commit (.+) · date (\S+) · machine (.+) · load (.+)$")


def header_of(path: Path) -> dict:
    if path.suffix == ".json":
        return json.loads(path.read_text(encoding="utf-8"))["header"]
    match = MD_HEADER.match(path.read_text(encoding="utf-8").split("\n", 1)[0])
    assert match, f"{path.name}: the first line is not the shared header"
    return dict(zip(HEADER_KEYS, match.groups(), strict=True))


def check_command(command: str) -> None:
    words = shlex.split(command)
    while words and re.fullmatch(r"[A-Z_]+=\S*", words[0]):  # environment settings before the command
        words = words[1:]
    if words[0] == "mlct":
        build_parser().parse_args(words[1:])  # exits (SystemExit) on a command this CLI does not take
    elif words[:2] == ["npm", "run"]:
        scripts = json.loads((ROOT / "package.json").read_text(encoding="utf-8"))["scripts"]
        assert words[2] in scripts, f"package.json has no script {words[2]!r}"
    elif words[0] == "node":
        assert (ROOT / words[1]).is_file(), f"{words[1]} does not exist"
    else:
        raise AssertionError(f"{command!r} is neither an mlct, npm nor node command")


@pytest.mark.parametrize("path", RESULTS, ids=[p.name for p in RESULTS])
def test_every_bench_result_names_the_command_that_rewrites_it(path: Path):
    header = header_of(path)
    assert set(header) == set(HEADER_KEYS)
    assert re.match(r"^[0-9a-f]{7,40}\b", header["commit"]), header["commit"]
    assert re.match(r"^\d{4}-\d\d-\d\dT\d\d:\d\d", header["date"]), header["date"]
    check_command(header["command"])
    twin = path.with_suffix(".json")
    if path.suffix == ".md" and twin.exists():
        assert path.read_text(encoding="utf-8").split("\n", 1)[0] == header_markdown(header_of(twin))


def test_stamping_puts_the_header_first_and_replaces_an_old_one(tmp_path: Path):
    js, md = tmp_path / "x.json", tmp_path / "x.md"
    js.write_text(json.dumps({"rows": [1, 2]}))
    md.write_text("# Title\n\ntext\n")
    first = bench_header("mlct bench quality --threads 1")
    stamp_header([js, md], first)
    again = first | {"command": "mlct bench quality", "load": None}
    stamp_header([js, md], again)
    assert list(json.loads(js.read_text())) == ["header", "rows"]
    assert json.loads(js.read_text())["header"] == again
    assert md.read_text() == header_markdown(again) + "\n\n# Title\n\ntext\n"
    assert header_markdown(again).endswith(" · load not recorded")
    assert header_of(md)["command"] == "mlct bench quality"
