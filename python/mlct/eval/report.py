"""Writers of the bench files: JSON for machines, Markdown for people. No measuring here."""

from __future__ import annotations

import datetime
import json
import os
import platform
import subprocess
from pathlib import Path


def provenance() -> dict:
    """Where and when a measurement was taken; CPU timings mean little without the load beside them."""
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=False)
        status = subprocess.run(["git", "status", "--porcelain"], capture_output=True, text=True, check=False)
        git_commit = commit.stdout.strip() or "uncommitted"
        git_dirty = bool(status.stdout.strip())
    except OSError:
        git_commit, git_dirty = "unknown", None
    return {
        "created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "git_commit": git_commit,
        "git_dirty": git_dirty,  # uncommitted changes in the tree when measured
        "machine": platform.machine(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "load_average_1m": os.getloadavg()[0],
    }


def write_json(path: Path, payload: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(payload, indent=2) + "\n", encoding="utf-8")


def write_bench_files(out: Path, payload: dict, markdown: str) -> list[Path]:
    """<out>.json (write_json) and <out>.md, the folder made; their paths."""
    js, md = out.with_suffix(".json"), out.with_suffix(".md")
    write_json(js, payload)
    md.write_text(markdown, encoding="utf-8")
    return [js, md]


def markdown_table(header: list[str], rows: list[list[str]], tight: bool = False) -> str:
    """A Markdown table; tight: the rule under the header written |---|---| rather than | --- | --- |."""
    rule = "|" + "---|" * len(header) if tight else "| " + " | ".join("---" for _ in header) + " |"
    lines = ["| " + " | ".join(header) + " |", rule]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def interval_text(value: dict | None, digits: int = 3) -> str:
    """'0.512 ± 0.004' from {'mean', 'ci95'}; '-' when the metric does not apply."""
    if value is None:
        return "-"
    return f"{value['mean']:.{digits}f} ± {value['ci95']:.{digits}f}"


def commit_text(meta: dict) -> str:
    """'<sha>' or '<sha> (+ uncommitted changes)' for the prose of a bench file."""
    return meta["git_commit"] + (" (+ uncommitted changes)" if meta.get("git_dirty") else "")


HEADER_KEYS = ("command", "commit", "date", "machine", "load")


def bench_header(command: str) -> dict:
    """The header every bench/NAME.{json,md} starts with: the command that rewrites the file, and the
    commit, date, machine and 1-minute load average of the measurement."""
    meta = provenance()
    return {
        "command": command,
        "commit": commit_text(meta),
        "date": meta["created"],
        "machine": f"{meta['processor']}, {meta['cpu_count']} CPUs",
        "load": round(meta["load_average_1m"], 2),
    }


def header_markdown(header: dict) -> str:
    """The header as the first line of a bench .md file."""
    load = "not recorded" if header["load"] is None else header["load"]
    return (
        f"> command `{header['command']}` · commit {header['commit']} · date {header['date']} · "
        f"machine {header['machine']} · load {load}"
    )


def stamp_header(paths: list[Path], header: dict) -> None:
    """Put `header` first in every .json (key "header") and .md (first line) of `paths`, in place of
    the header they had."""
    for path in paths:
        if path.suffix == ".json":
            payload = json.loads(path.read_text(encoding="utf-8"))
            if isinstance(payload, dict):
                payload.pop("header", None)
                write_json(path, {"header": header} | payload)
        elif path.suffix == ".md":
            text = path.read_text(encoding="utf-8")
            if text.startswith("> command `"):
                text = text.split("\n", 1)[1].lstrip("\n") if "\n" in text else ""
            path.write_text(header_markdown(header) + "\n\n" + text, encoding="utf-8")
