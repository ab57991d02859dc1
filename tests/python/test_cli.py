"""The one CLI: every subcommand is registered, and an OS error is one line, not a traceback."""

from __future__ import annotations

import subprocess
import sys

import numpy as np

from mlct.cli import build_parser, main

SUBCOMMANDS = {
    "prepare-data", "skeleton-template", "render", "train-ae", "encode", "bench-ae", "train-ct", "generate",
    "gallery", "train-evaluator", "bench", "bench-actions", "bench-styles", "plot-wrists", "bench-prompts",
    "bench-physics", "bench-hard", "bench-style-kept", "bench-timeline", "export", "export-embeddings",
    "label-table", "runs-from-models", "app", "rebuild", "bench-recognisers", "export-web-graphs",
}


def test_every_subcommand_is_registered():
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    assert set(sub.choices) == SUBCOMMANDS


def test_an_os_error_is_one_line(tmp_path, capsys):
    motion = tmp_path / "walk.npy"
    np.save(motion, np.zeros((10, 22, 3), np.float32))
    (tmp_path / "taken").write_text("a file, not a folder")
    assert main(["render", str(motion), "--out", str(tmp_path / "taken" / "walk.gif")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("mlct render: error: [Errno 17] File exists:") and "\n" not in err


def test_a_subcommand_module_that_fails_to_import_stops_the_cli():
    # sys.modules[name] = None makes `import name` raise ImportError, as a broken module would
    code = (
        "import sys; sys.modules['mlct.eval.physics_bench'] = None; "
        "from mlct.cli import main; main(['--help'])"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 1
    assert "Error: import of mlct.eval.physics_bench halted; None in sys.modules" in done.stderr
    assert "usage: mlct" not in done.stdout
