from __future__ import annotations

import numpy as np

from mlct.cli import main


def test_render_writes_gif_and_strip(tiny_corpus, tmp_path):
    src = tiny_corpus / "new_joints" / "dataset-2_walk-turn-left_normal_001_00.npy"
    out = tmp_path / "walk.gif"
    assert main(["render", str(src), "--out", str(out)]) == 0
    assert out.read_bytes()[:6] in (b"GIF89a", b"GIF87a")
    assert out.with_suffix(".png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_render_accepts_features_and_rejects_bad_extension(tiny_corpus, tmp_path, capsys):
    src = tiny_corpus / "new_joint_vecs" / "dataset-2_walk-turn-left_normal_001_00.npy"
    assert main(["render", str(src), "--out", str(tmp_path / "x.gif"), "--no-strip"]) == 0
    assert main(["render", str(src), "--out", str(tmp_path / "x.avi")]) == 2
    assert "must end in .gif or .mp4" in capsys.readouterr().err
    bad = tmp_path / "bad.npy"
    np.save(bad, np.zeros((3, 4, 5, 6)))
    assert main(["render", str(bad), "--out", str(tmp_path / "y.gif")]) == 2
