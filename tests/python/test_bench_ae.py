from __future__ import annotations

import json
import shutil

from test_autoencoder import _run_config

from mlct.data.corpus import load_split
from mlct.eval.ae_bench import bench_autoencoders, rare_action_motions


def test_rare_actions_come_from_the_labels_and_need_them(tiny_corpus, tmp_path):
    test = load_split(tiny_corpus, "test")
    assert len(rare_action_motions(tiny_corpus, test)) == len(test)  # 3 clips: every action is rare
    bare = tmp_path / "bare"
    shutil.copytree(tiny_corpus, bare)
    (bare / "labels.json").unlink()
    assert rare_action_motions(bare, test) == []


def test_bench_ae_writes_a_row_per_run_and_marks_untrained_ones(tiny_corpus, tmp_path):
    from mlct.train.ae import train

    train(_run_config(tiny_corpus, 3, position_weight=4.0, balance=0.5), tmp_path / "runs" / "tiny")
    runs = [tmp_path / "runs" / "tiny", tmp_path / "runs" / "nothing"]
    tiny, nothing = bench_autoencoders(runs, None, tmp_path / "b")
    assert nothing == {"run": "nothing", "status": "not trained"}
    assert (tiny["position_weight"], tiny["balance"], tiny["steps"]) == (4.0, 0.5, 3)
    assert tiny["test_rare_actions"] > 0 and tiny["test_rare_mpjpe_mm"] > 0
    assert 0 <= tiny["test_movement_kept"] < 10
    assert json.loads((tmp_path / "b" / "ae.json").read_text())["rows"][0]["run"] == "tiny"
    md = (tmp_path / "b" / "ae.md").read_text().splitlines()
    header = next(line for line in md if line.startswith("| run"))
    row = next(line for line in md if line.startswith("| tiny"))
    untrained = next(line for line in md if "not trained" in line)
    assert header.count("|") == row.count("|") == untrained.count("|")
    assert "| 1 / 4 | 0.5 | 3 |" in row
    # a run that is no longer on this machine keeps the row measured earlier; one never measured does not
    shutil.rmtree(tmp_path / "runs" / "tiny")
    kept, still = bench_autoencoders(runs, None, tmp_path / "b")
    assert kept == tiny and still == nothing
