from __future__ import annotations

import numpy as np
import pytest

from mlct.data.features import canonicalize, joints_to_features
from mlct.data.skeleton import SMPL22, SMPL22_TPOSE
from mlct.eval.labels import action_prompt, feature_swings
from mlct.eval.prompts_bench import labelwise_labels
from mlct_export.anchor_calibration import knn_labels


def test_knn_labels_vote_and_break_ties_by_the_nearest():
    bank = np.array([[1, 0], [0.9, 0.1], [0, 1], [0.1, 0.9]], dtype=np.float32)
    labels = np.array(["wave", "wave", "walk", "walk"])
    q = np.array([[1, 0.05], [0.05, 1]], dtype=np.float32)
    assert knn_labels(q, bank, labels, k=3).tolist() == ["wave", "walk"]
    # k = 2 with one vote each: the nearest neighbour's label wins
    q2 = np.array([[0.7, 0.69]], dtype=np.float32)
    assert knn_labels(q2, bank, labels, k=2).tolist() == ["wave"]


def test_labelwise_names_a_label_with_fewer_motions_than_k():
    # two "respond" motions right beside the query, five "walk" motions a little further: the
    # majority of the 5 nearest says walk (3 votes against 2); label-wise, respond's own two are nearer
    angles = [0.05, 0.06, 0.3, 0.31, 0.32, 0.33, 0.34]
    bank = np.array([[np.cos(a), np.sin(a)] for a in angles])
    labels = np.array(["respond", "respond", "walk", "walk", "walk", "walk", "walk"])
    q = np.array([[1.0, 0.0]])
    assert knn_labels(q, bank, labels, k=5).tolist() == ["walk"]
    assert labelwise_labels(q, bank, labels, k=5).tolist() == ["respond"]
    # the scores are mean cosines of each label's own nearest: checked against a direct computation
    sims = bank @ q[0]
    respond = sims[:2].mean()
    walk = np.sort(sims[2:])[::-1][:5].mean()
    assert respond > walk


def test_labelwise_names_a_label_with_one_motion_and_the_canonical_prompt():
    bank = np.array([[1, 0], [0, 1], [0.1, 1]], dtype=np.float32)
    labels = np.array(["kick", "walk", "walk"])
    assert labelwise_labels(bank, bank, labels, k=3).tolist() == ["kick", "walk", "walk"]
    assert action_prompt("walk") == "a person walks forward"


def _standing_with_wrist(offset: np.ndarray) -> np.ndarray:
    """A standing T-pose whose right wrist moves by offset[t] (T, 3): HumanML3D features."""
    rest = SMPL22.rest_pose(np.full(22, 0.2), SMPL22_TPOSE)
    rest[:, 1] += 1.0 - rest[:, 1].min()
    joints = np.repeat(rest[None], len(offset), 0)
    joints[:, SMPL22.index("r_wrist")] += offset
    return joints_to_features(canonicalize(joints))


def test_wrist_swings_count_a_wave_and_not_a_raise():
    t = np.arange(81) / 20
    wave = np.zeros((81, 3))
    wave[:, 0] = 0.10 * np.sin(2 * np.pi * 2.5 * t)  # a 2.5 Hz swing of 10 cm for 4 s: 10 peaks
    assert feature_swings(_standing_with_wrist(wave)) == 10
    raise_ = np.zeros((81, 3))
    raise_[:, 1] = 0.3 * (1 - np.cos(2 * np.pi * 0.25 * t)) / 2  # up by 30 cm over 2 s and back
    assert feature_swings(_standing_with_wrist(raise_)) == 1
    small = wave * 0.2  # 2 cm: a tremor, not a swing
    assert feature_swings(_standing_with_wrist(small)) == 0


def test_typical_lengths_are_the_label_medians_inside_the_generators_range():
    from types import SimpleNamespace

    from mlct.eval.labels import typical_frames

    recs = [SimpleNamespace(name=f"d{i}", length=n) for i, n in enumerate([40, 50, 60])]
    recs += [SimpleNamespace(name="tiny", length=5), SimpleNamespace(name="huge", length=900)]
    label_of = {"d0": "dash", "d1": "dash", "d2": "dash", "tiny": "bow", "huge": "walk"}
    assert typical_frames(recs, label_of, "dash") == 50
    assert typical_frames(recs, label_of, "bow") == 20  # 1 s, the shortest a prompt may ask
    assert typical_frames(recs, label_of, "walk") == 196  # the autoencoder's longest motion


def test_a_real_wave_swings_a_wrist(tiny_corpus):
    from mlct.data.corpus import load_split

    wave = next(r for r in load_split(tiny_corpus, "train") if "wave-right-hand" in r.name)
    assert feature_swings(wave.features) >= 3


def test_bench_styles_counts_real_swings_per_style_and_names_unknown_labels(tiny_corpus, tmp_path):
    import json

    from mlct.eval.styles import StyleBenchConfig, run_style_bench, style_prompt

    assert style_prompt("wave-both-hands", "normal") == "a person waves both hands normally"
    assert style_prompt("wave-right-hand", "active") == "a person waves the right hand actively"
    cfg = StyleBenchConfig(runs=(), actions=("wave-right-hand",), data=tiny_corpus, out=tmp_path / "s")
    js, md = run_style_bench(cfg)
    rows = json.loads(js.read_text())["actions"]["wave-right-hand"]["styles"]
    assert list(rows) == ["exhausted"]  # the fixture's one wave (its mirror is a left-hand wave)
    assert rows["exhausted"]["clips"] == 1 and rows["exhausted"]["real"] >= 3
    assert rows["exhausted"]["prompts"] == {"styled": "a person waves the right hand in an exhausted way"}
    text = md.read_text()
    assert "## wave-right-hand (" in text and "| exhausted | 1 |" in text
    with pytest.raises(ValueError, match=r"unknown action label\(s\) \['fly'\]"):
        run_style_bench(StyleBenchConfig(runs=(), actions=("fly",), data=tiny_corpus, out=tmp_path / "x"))
