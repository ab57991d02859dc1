from __future__ import annotations

import numpy as np

from mlct.eval.actions import action_prompt, knn_labels, render_markdown, text_topk_hits


def test_knn_labels_vote_and_break_ties_by_the_nearest():
    bank = np.array([[1, 0], [0.9, 0.1], [0, 1], [0.1, 0.9]], dtype=np.float32)
    labels = np.array(["wave", "wave", "walk", "walk"])
    q = np.array([[1, 0.05], [0.05, 1]], dtype=np.float32)
    assert knn_labels(q, bank, labels, k=3).tolist() == ["wave", "walk"]
    # k = 2 with one vote each: the nearest neighbour's label wins
    q2 = np.array([[0.7, 0.69]], dtype=np.float32)
    assert knn_labels(q2, bank, labels, k=2).tolist() == ["wave"]


def test_knn_leave_one_out_skips_the_motion_itself():
    bank = np.array([[1, 0], [0, 1], [0.1, 1]], dtype=np.float32)
    labels = np.array(["kick", "walk", "walk"])
    # without leaving itself out, the lone kick recognises itself; with it, it cannot
    assert knn_labels(bank, bank, labels, k=1).tolist() == ["kick", "walk", "walk"]
    assert knn_labels(bank, bank, labels, k=1, exclude_self=True).tolist() == ["walk", "walk", "walk"]


def test_text_top3_hits():
    motions = np.eye(4, dtype=np.float32)
    prompts = np.eye(4, dtype=np.float32)
    assert text_topk_hits(motions, prompts, np.array([0, 1, 2, 3]), k=1).all()
    assert not text_topk_hits(motions, prompts, np.array([1, 0, 3, 2]), k=1).any()


def test_markdown_lists_every_label_rarest_first():
    result = {
        "config": {"samples": 2, "nfe": 2, "omega": 4.0, "seconds": 4.0, "k": 5, "evaluator": "ev"},
        "train_motions": {"walk": 300, "kick": 4},
        "rows": {
            "real test": {"walk": {"n": 3, "knn": 1.0, "text_top3": 1.0}},
            "m": {
                "walk": {"n": 2, "knn": 1.0, "text_top3": 0.5},
                "kick": {"n": 2, "knn": 0.0, "text_top3": 1.0},
            },
        },
    }
    md = render_markdown(result)
    assert md.index("| kick | 4 |") < md.index("| walk | 300 |")
    assert "| kick | 4 | - | - | 0.00 | 1.00 |" in md
    assert "m 1/2" in md and "real test 1/1" in md
    assert action_prompt("walk") == "a person walks forward"
