from __future__ import annotations

import numpy as np
import pytest
from conftest import write_hml_fixture

from mlct.data.corpus import MotionTextDataset, corpus_layout, load_split, load_stats, pad_batch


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


def test_label_filter_ors_within_a_field_and_ands_across_fields(tiny_corpus):
    from mlct.data.corpus import label_filter

    ids = [r.name for r in load_split(tiny_corpus, "train")]
    waves = label_filter(tiny_corpus, ids, ("action=wave-*",))
    assert sorted(np.array(ids)[waves]) == sorted(i for i in ids if "wave-" in i)  # the clip and its mirror
    both = label_filter(tiny_corpus, ids, ("action=wave-*", "action=bow", "style=exhausted"))
    assert both.tolist() == waves.tolist()  # the bow is active, not exhausted
    with pytest.raises(ValueError, match="no training motion matches"):
        label_filter(tiny_corpus, ids, ("action=wave-*", "style=normal"))
    with pytest.raises(ValueError, match="'action' is not field=pattern"):
        label_filter(tiny_corpus, ids, ("action",))


def test_oversampled_weights_give_the_chosen_their_share_in_proportion_to_the_base():
    from mlct.data.corpus import oversampled_weights

    chosen = np.array([True, False, False, True])
    w = oversampled_weights(None, chosen, 0.25)
    np.testing.assert_allclose(w, [0.125, 0.375, 0.375, 0.125])
    w = oversampled_weights(np.array([0.1, 0.2, 0.3, 0.4]), chosen, 0.5)
    np.testing.assert_allclose(w, [0.1, 0.2, 0.3, 0.4])  # they had half already
    w = oversampled_weights(np.array([0.3, 0.2, 0.3, 0.2]), chosen, 0.8)
    np.testing.assert_allclose(w, [0.48, 0.08, 0.12, 0.32])
    np.testing.assert_allclose(oversampled_weights(None, np.ones(3, bool), 0.25), [1 / 3] * 3)
