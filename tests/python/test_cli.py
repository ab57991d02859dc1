"""The one CLI: every subcommand is registered, and an OS error is one line, not a traceback."""

from __future__ import annotations

import numpy as np

from mlct.cli import build_parser, main

SUBCOMMANDS = {
    "prepare-data", "skeleton-template", "render", "train-ae", "encode", "bench-ae", "train-ct", "generate",
    "gallery", "train-evaluator", "bench", "bench-actions", "bench-styles", "plot-wrists", "export", "app",
    "rebuild",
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
