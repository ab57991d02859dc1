"""The README's `mlct` commands work as written on a fresh clone: each one that needs neither a
trained PyTorch run nor the dataset runs in a temp folder, in README order, exits 0 and writes
every file its --out names."""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

README = Path(__file__).resolve().parents[2] / "README.md"
COMMAND_TIMEOUT_S = 600
# Subcommands this test does not run, and why.
NOT_RUN = {
    "prepare-data": "needs the Bandai Namco BVH archive, which is not in the repository",
    "train-ae": "trains for hours on the prepared dataset",
    "encode": "needs a trained autoencoder run and the dataset",
    "train-ct": "trains for hours on encoded latents",
    "export": "needs a trained stage-2 run",
    "train-evaluator": "trains on the prepared dataset",
    "bench": "every benchmark needs trained runs, the dataset or the evaluator",
    "label-table": "needs the prepared dataset",
    "runs-from-models": "writes two run folders from the shipped models (test_runs_from_models.py)",
    "rebuild": "retrains and re-benchmarks everything",
    "skeleton-template": "reads the user's own BVH clip, which the repository does not hold",
    "app": "serves until interrupted; covered by test_app_gradio.py",
}
# Arguments that point into folders a fresh clone does not have (mlct.cli's DEFAULT_DATA and
# train-ct's runs/): a command naming them needs the dataset or a trained run, whatever its subcommand.
NEEDS_UNSHIPPED = {"data": "reads the prepared dataset", "runs": "reads a trained run"}
MUST_RUN = {"generate", "render"}
FENCE = re.compile(r"^```sh\s*$\n(.*?)^```\s*$", re.MULTILINE | re.DOTALL)


def readme_commands(text: str) -> list[list[str]]:
    """Each `mlct ...` command in the ```sh blocks, comments stripped, `a && b` split in two."""
    commands = []
    for block in FENCE.findall(text):
        for line in block.splitlines():
            if not line.startswith("mlct "):
                continue
            words = shlex.split(line, comments=True)
            while "&&" in words:
                cut = words.index("&&")
                commands.append(words[:cut])
                words = words[cut + 1 :]
            commands.append(words)
    return [c for c in commands if c and c[0] == "mlct"]


def why_not_run(command: list[str]) -> str | None:
    if len(command) < 2:
        return "no subcommand"
    if command[1] in NOT_RUN:
        return NOT_RUN[command[1]]
    for word in command[2:]:
        top = Path(word.split("=", 1)[-1]).parts[:1]
        if top and top[0] in NEEDS_UNSHIPPED:
            return NEEDS_UNSHIPPED[top[0]]
    return None


def out_paths(command: list[str]) -> list[str]:
    paths = [after for word, after in zip(command, command[1:], strict=False) if word == "--out"]
    return paths + [w.removeprefix("--out=") for w in command if w.startswith("--out=")]


def test_parser_reads_fences_comments_and_chains() -> None:
    text = (
        "```sh\n"
        'mlct generate "a # b" --out a.npy   # a comment\n'
        "npm test\n"
        "mlct train-evaluator && mlct bench\n"
        "```\n"
        "```python\nmlct render x.npy --out y.gif\n```\n"
    )
    commands = readme_commands(text)
    assert commands == [
        ["mlct", "generate", "a # b", "--out", "a.npy"],
        ["mlct", "train-evaluator"],
        ["mlct", "bench"],
    ]
    assert [why_not_run(c) is None for c in commands] == [True, False, False]
    assert why_not_run(["mlct", "render", "data/bandai-hml/new_joints/x.npy", "--out", "w.gif"])
    assert why_not_run(["mlct", "generate", "x", "--run", "runs/ct", "--out", "w.npy"])
    assert out_paths(["mlct", "generate", "x", "--out", "a.bvh", "--out=b.glb"]) == ["a.bvh", "b.glb"]


def test_readme_commands_run_from_a_fresh_folder(tmp_path: Path) -> None:
    commands = readme_commands(README.read_text(encoding="utf-8"))
    assert commands, "README.md has no `mlct` lines in ```sh blocks"
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "MPLBACKEND": "Agg"}
    ran = set()
    for command in commands:
        if why_not_run(command) is not None:
            continue
        shown = shlex.join(command)
        outs = out_paths(command)
        assert outs, f"{shown}: names no --out, so nothing shows that it worked"
        done = subprocess.run(
            [sys.executable, "-m", "mlct.cli", *command[1:]],
            cwd=tmp_path,
            env=env,
            capture_output=True,
            text=True,
            timeout=COMMAND_TIMEOUT_S,
        )
        assert done.returncode == 0, f"{shown} exited {done.returncode}:\n{done.stderr[-2000:]}"
        for out in outs:
            path = tmp_path / out
            assert path.is_file() and path.stat().st_size > 0, f"{shown} did not write {out}"
        ran.add(command[1])
    assert MUST_RUN <= ran, f"README.md has no runnable {sorted(MUST_RUN - ran)} command"
