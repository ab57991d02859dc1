from __future__ import annotations

import numpy as np
import pytest
from conftest import write_hml_fixture

from mlct.data import MotionTextDataset, corpus_layout, load_split, load_stats, pad_batch


@pytest.mark.parametrize("joints, dim, name", [(22, 263, "smpl22"), (21, 251, "kit21")])
def test_loader_reads_humanml3d_and_kit_layouts(tmp_path, joints, dim, name):
    write_hml_fixture(tmp_path, joints, dim)
    assert corpus_layout(tmp_path).name == name
    train = load_split(tmp_path, "train", with_joints=True)
    # motion 0 has a whole-motion caption set plus one caption for 0.0-1.5 s (a sub-motion)
    names = [r.name for r in train]
    assert "000000" in names and "000000@0.0-1.5" in names
    sub = next(r for r in train if r.name == "000000@0.0-1.5")
    assert sub.length == 30 and sub.captions == ["only the start"]
    assert all(r.features.shape[1] == dim for r in train)
    test = load_split(tmp_path, "test")
    assert [r.name for r in test] == ["000005"]  # ids without files are skipped


def test_dataset_normalises_and_pads(tmp_path):
    write_hml_fixture(tmp_path, 22, 263)
    mean, std = load_stats(tmp_path)
    ds = MotionTextDataset(load_split(tmp_path, "train"), mean + 1, std * 2)
    x, caption, n = ds[0]
    np.testing.assert_allclose(x, (ds.records[0].features - 1) / 2, rtol=1e-6)
    feats, mask, caps, lengths = pad_batch([ds[0], ds[1]], max_frames=64)
    assert feats.shape == (2, 64, 263) and mask.sum(1).tolist() == lengths.tolist()


def test_missing_corpus_says_how_to_build_one(tmp_path):
    with pytest.raises(FileNotFoundError, match="prepare-data"):
        load_stats(tmp_path)
    with pytest.raises(ValueError, match="split must be one of"):
        load_split(tmp_path, "dev")
