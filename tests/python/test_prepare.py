from __future__ import annotations

import hashlib
import json
import shutil

import numpy as np
import pytest

from mlct.data.corpus import load_split, load_stats
from mlct.data.prepare import ClipLabel, give_every_action_a_training_clip, prepare, split_clips


def _digest(folder) -> dict[str, str]:
    return {
        p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and p.name != "report.json"
    }


def _bad_folder(tmp_path, real_bvh_files):
    src = tmp_path / "src"
    src.mkdir()
    for f in real_bvh_files:
        shutil.copy(f, src / f.name)
    good = real_bvh_files[0].read_text()
    (src / "truncated.bvh").write_text(good[: len(good) // 2])
    lines = good.splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.startswith("Frame Time")) + 3
    (src / "channels.bvh").write_text("\n".join(lines[:k] + [lines[k] + " 1.0"] + lines[k + 1 :]))
    (src / "nan.bvh").write_text(
        "\n".join(lines[:k] + [lines[k].replace(lines[k].split()[3], "nan", 1)] + lines[k + 1 :])
    )
    (src / "empty.bvh").write_text(good[: good.index("Frames:")] + "Frames: 0\nFrame Time: 0.0333333\n")
    (src / "alien.bvh").write_text(good.replace("UpperLeg_L", "LeftThigh"))
    rows = ["file,action,style"] + [f"{p.name},walk,normal" for p in sorted(src.glob("*.bvh"))]
    (src / "labels.csv").write_text("\n".join(rows) + "\n")
    return src


def test_bad_files_are_skipped_with_reasons_and_rerun_is_identical(tmp_path, real_bvh_files):
    src = _bad_folder(tmp_path, real_bvh_files)
    out = tmp_path / "corpus"
    rep = prepare(src, out, src / "labels.csv", workers=1)
    reasons = {s["clip"]: s["reason"] for s in rep["skipped"]}
    assert set(reasons) == {"truncated", "channels", "nan", "empty", "alien"}
    assert "truncated" in reasons["truncated"] or "wrong channel count" in reasons["truncated"]
    assert "wrong channel count" in reasons["channels"]
    assert "NaN" in reasons["nan"]
    assert "zero-length" in reasons["empty"]
    assert "unknown skeleton" in reasons["alien"]
    assert rep["clips_converted"] == 3
    saved = json.loads((out / "report.json").read_text())
    assert len(saved["skipped"]) == 5
    first = _digest(out)
    prepare(src, out, src / "labels.csv", workers=1)
    assert _digest(out) == first  # idempotent


def test_failed_run_leaves_the_old_corpus_intact(tmp_path, real_bvh_files):
    src = _bad_folder(tmp_path, real_bvh_files)
    out = tmp_path / "corpus"
    prepare(src, out, src / "labels.csv", workers=1)
    before = _digest(out)
    with pytest.raises(FileNotFoundError):
        prepare(tmp_path / "does-not-exist", out, None, workers=1)
    assert _digest(out) == before
    assert not list(tmp_path.glob(".corpus.building-*"))


def test_corpus_layout_and_mirrors(tiny_corpus):
    for sub in ("new_joints", "new_joint_vecs", "texts"):
        assert (tiny_corpus / sub).is_dir()
    mean, std = load_stats(tiny_corpus)
    assert mean.shape == std.shape == (263,)
    ids = (tiny_corpus / "all.txt").read_text().split()
    assert sum(i.startswith("M") for i in ids) == len(ids) // 2
    text = (tiny_corpus / "texts" / f"{ids[0]}.txt").read_text().splitlines()
    assert len(text) == 3 and all(line.count("#") == 3 and line.endswith("#0.0#0.0") for line in text)
    labels = json.loads((tiny_corpus / "labels.json").read_text())
    mirrored = {r["id"]: r["action"] for r in labels if r["mirrored"]}
    assert mirrored["Mdataset-2_walk-turn-left_normal_001_00"] == "walk-turn-right"
    j = np.load(tiny_corpus / "new_joints" / "dataset-2_walk-turn-left_normal_001_00.npy")
    f = np.load(tiny_corpus / "new_joint_vecs" / "dataset-2_walk-turn-left_normal_001_00.npy")
    assert j.shape[0] == f.shape[0] + 1


def test_splits_are_by_clip_and_stratified():
    labels = [
        ClipLabel(f"{a}_{s}_{k}.bvh", f"{a}_{s}_{k}", a, s)
        for a in ("walk", "run")
        for s in ("x", "y")
        for k in range(20)
    ]
    splits = split_clips(labels, seed=0)
    for a in ("walk", "run"):
        for s in ("x", "y"):
            got = [splits[f"{a}_{s}_{k}"] for k in range(20)]
            assert got.count("test") == 2 and got.count("val") == 2
    assert split_clips(labels, seed=0) == splits
    assert split_clips(labels, seed=1) != splits


def test_every_action_gets_a_training_clip_from_val_first():
    splits = {"kick_1": "val", "kick_2": "test", "bow_1": "test", "walk_1": "train", "walk_2": "val"}
    actions = {"kick_1": "kick", "kick_2": "kick", "bow_1": "bow", "walk_1": "walk", "walk_2": "walk"}
    moved = give_every_action_a_training_clip(actions, splits)
    assert sorted(moved) == ["bow_1", "kick_1"]
    assert splits == {
        "kick_1": "train",
        "kick_2": "test",
        "bow_1": "train",
        "walk_1": "train",
        "walk_2": "val",
    }
    assert give_every_action_a_training_clip(actions, splits) == []  # nothing left to move


def test_loader_reads_our_corpus(tiny_corpus):
    recs = load_split(tiny_corpus, "train", with_joints=True)
    assert recs and all(r.features.shape[1] == 263 and len(r.captions) == 3 for r in recs)
    assert all(r.joints is not None and r.joints.shape[0] == r.length + 1 for r in recs)
