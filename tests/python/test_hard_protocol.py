"""The hard R-precision protocol: pools really are built from confusable captions, and R@k counts ranks."""

from __future__ import annotations

import numpy as np
import pytest

from mlct import SHIPPED_MODELS_DIR
from mlct.eval.hard_protocol import (
    TIER_FAMILY,
    TIER_MIRROR,
    TIER_OTHER,
    TIER_STYLE,
    CaptionBank,
    HardPools,
    action_family,
    confusion_tier,
    hard_r_precision,
    mirror_action,
)


def test_tiers_follow_the_labels():
    raise_right = ("raise-up-right-hand", "normal")
    assert mirror_action("raise-up-right-hand") == "raise-up-left-hand"
    assert mirror_action("walk-turn-left") == "walk-turn-right"
    assert mirror_action("wave-both-hands") == "wave-both-hands"
    assert confusion_tier(raise_right, raise_right) is None
    assert confusion_tier(raise_right, ("raise-up-left-hand", "normal")) == TIER_MIRROR
    assert confusion_tier(raise_right, ("raise-up-left-hand", "elderly")) == TIER_FAMILY
    assert confusion_tier(raise_right, ("raise-up-right-hand", "elderly")) == TIER_STYLE
    assert confusion_tier(raise_right, ("wave-both-hands", "normal")) == TIER_FAMILY
    assert confusion_tier(raise_right, ("walk", "normal")) == TIER_OTHER
    # a side-less action has no mirrored label: its mirror is itself, which is the same label
    assert confusion_tier(("walk", "normal"), ("walk", "happy")) == TIER_STYLE
    assert action_family("walk-back") == action_family("run") == "locomotion"
    assert action_family("bye") == action_family("guide") == "greeting"
    assert action_family("dance-short") == "dance-short"


# A synthetic bank: each caption sits at a known 2-D point, so the nearest captions are known.
BANK = [
    # (label, caption, embedding)
    (("raise-up-right-hand", "normal"), "a person raises the right hand", (0.0, 0.0)),
    (("raise-up-right-hand", "normal"), "someone lifts the right hand", (0.05, 0.0)),  # same label
    (("walk", "normal"), "a person raises a hand and walks", (0.1, 0.0)),  # nearest, but tier 3
    (("raise-up-left-hand", "normal"), "a person raises the left hand", (0.3, 0.0)),  # tier 0
    (("raise-up-right-hand", "happy"), "a happy person raises the right hand", (0.4, 0.0)),  # tier 1
    (("wave-right-hand", "normal"), "a person waves the right hand", (0.5, 0.0)),  # tier 2
    (("raise-up-left-hand", "normal"), "someone lifts the left hand", (2.0, 0.0)),  # tier 0, far
    (("walk", "happy"), "a happy person walks", (3.0, 0.0)),  # tier 3
    (("bow", "normal"), "a person bows", (4.0, 0.0)),  # tier 3
]


def _bank():
    labels = [label for label, _, _ in BANK]
    bank = CaptionBank.build(labels, [[caption] for _, caption, _ in BANK])
    return bank, np.array([e for _, _, e in BANK], dtype=np.float64)


def test_a_pool_is_its_caption_and_the_nearest_confusable_captions():
    bank, text = _bank()
    motions = [("raise-up-right-hand", "normal"), ("walk", "normal")]
    hard = HardPools(motions, bank, text, pool=4)
    pools = hard.pools([0, 2])
    # raise right / normal: its own caption, then the nearest three of tiers 0-2 in text space; the walk
    # caption is nearer than all of them but of an unrelated action, and the other caption of its own
    # label is never a distractor
    assert pools[0].tolist() == [0, 3, 4, 5]
    assert [int(hard.tier[0, j]) for j in pools[0, 1:]] == [TIER_MIRROR, TIER_STYLE, TIER_FAMILY]
    # walk / normal: one confusable caption (walk / happy, tier 1), filled with the nearest tier 3
    assert pools[1, 0] == 2 and pools[1, 1] == 7
    assert set(pools[1, 2:].tolist()) == {0, 1} and all(hard.tier[1, j] == TIER_OTHER for j in pools[1, 2:])
    assert hard.tier_counts(pools).tolist() == [1, 2, 1, 2]


def test_a_text_of_the_motions_own_label_is_no_distractor_even_when_shared():
    labels = [("walk", "normal"), ("run", "normal"), ("run", "happy"), ("walk", "happy")]
    captions = [["a person moves"], ["a person moves", "someone runs"], ["a happy run"], ["a happy walk"]]
    bank = CaptionBank.build(labels, captions)
    assert len(bank.texts) == 4 and bank.text_labels[0] == {("walk", "normal"), ("run", "normal")}
    hard = HardPools([("run", "normal")], bank, np.eye(4), pool=3)
    assert hard.tier[0, 0] == -1  # "a person moves" also describes run / normal
    with pytest.raises(ValueError, match="is not a caption of motion 0"):
        hard.pool_of(0, 2)


def test_too_few_distractors_is_one_clear_error():
    bank = CaptionBank.build([("walk", "normal"), ("run", "normal")], [["a walk"], ["a run"]])
    with pytest.raises(ValueError, match="fewer than 31 distractor captions"):
        HardPools([("walk", "normal")], bank, np.zeros((2, 3)))


def test_hard_r_precision_counts_the_rank_of_the_own_caption():
    text = np.array([[0.0], [1.0], [2.0], [3.0]])
    pools = np.array([[0, 1, 2], [1, 0, 2], [3, 0, 1]])
    # motion 0 at 0.1: own caption 0 nearest (rank 0); motion 1 at 0.4: caption 0 nearer than its own 1
    # (rank 1); motion 2 at 1.0: its own caption 3 is the farthest of its pool (rank 2)
    motion = np.array([[0.1], [0.4], [1.0]])
    assert hard_r_precision(motion, text, pools, top_k=3).tolist() == pytest.approx([1 / 3, 2 / 3, 1.0])


@pytest.mark.skipif(not (SHIPPED_MODELS_DIR / "manifest.json").exists(), reason="no shipped models")
def test_the_bench_generates_what_the_pipeline_generates():
    from mlct.data.features import canonicalize, joints_to_features
    from mlct.eval.hard_bench import OnnxFeatures

    for understood in (False, True):
        generate = OnnxFeatures(SHIPPED_MODELS_DIR, 2, 4.0, understood, threads=1)
        prompt = "a person walks forward"
        expected = generate.pipeline.generate(prompt, 2, 4.0, 61 / 20, 7, understood=understood)
        features = generate("a person walks forward", 60, 7)
        assert features.shape == (60, 263)
        np.testing.assert_array_equal(features, joints_to_features(canonicalize(expected.joints)))


def test_rows_left_out_with_only_keep_their_previous_measurement(tmp_path):
    import json

    from mlct.eval.hard_bench import _merge_previous

    path = tmp_path / "quality_hard.json"
    meta = {"created": "then", "git_commit": "abc", "git_dirty": False, "load_average_1m": 1.0}
    rows = [{"key": "real", "metrics": {"fid": 1}}, {"key": "onnx-nfe2-understood", "metrics": {"fid": 2}}]
    path.write_text(json.dumps({"meta": meta, "rows": rows}))
    new = {"key": "onnx-nfe2-understood", "metrics": {"fid": 3}, "measured": {"created": "now"}}
    merged = _merge_previous(path, [new])
    assert [r["key"] for r in merged] == ["real", "onnx-nfe2-understood"]
    assert merged[0]["metrics"] == {"fid": 1} and merged[0]["measured"]["created"] == "then"
    assert merged[1] is new
