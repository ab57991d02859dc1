"""bench-recognisers: every rule scored on real motions, the choice by the test motions' mean over labels."""

from __future__ import annotations

import numpy as np

from mlct.eval import recognisers_bench as rb


def _clusters(seed: int, counts: dict[str, int], spread: float) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    centres = {"walk": [1.0, 0.0, 0.0], "wave": [0.0, 1.0, 0.0], "respond": [0.95, 0.3, 0.0]}
    rows, labels = [], []
    for label, n in counts.items():
        rows.append(np.asarray(centres[label]) + spread * rng.standard_normal((n, 3)))
        labels += [label] * n
    return np.concatenate(rows), np.array(labels)


def test_rules_are_scored_per_label_and_the_choice_follows_the_test_motions():
    bank, bank_labels = _clusters(0, {"walk": 40, "wave": 40, "respond": 2}, 0.05)
    test, test_labels = _clusters(1, {"walk": 10, "wave": 10, "respond": 3}, 0.05)
    rows = rb.score_rules(bank, bank_labels, test, test_labels, ks=(1, 5))
    assert set(rows) == {"majority k=1", "majority k=5", "labelwise k=1", "labelwise k=5"}
    # respond lies beside walk: its 2 training motions lose the vote of 5 to 3 walks; label-wise they win
    maj, lab = rows["majority k=5"]["test"], rows["labelwise k=5"]["test"]
    assert maj["per_label"]["respond"] == {"share": 0.0, "n": 3}
    assert lab["per_label"]["respond"] == {"share": 1.0, "n": 3}
    assert lab["mean_over_labels"] == 1.0 and maj["mean_over_labels"] == 2 / 3
    assert lab["labels_at_least_0.6"] == 3 and lab["labels"] == 3
    assert rows["majority k=5"]["train_left_out"]["per_label"]["respond"]["share"] == 0.0
    chosen = rb.choose(rows)
    assert rows[chosen]["test"]["mean_over_labels"] == 1.0
    md = rb.markdown({
        "rows": rows, "chosen": chosen, "evaluator": "runs/evaluator", "evaluator_sha256": "ab" * 32,
        "train_motions": 82, "test_motions": 23, "data": "data/x",
        "measured": {"git_commit": "0" * 40, "created": "2026-12-21"},
    })  # fmt: skip
    assert f"Chosen: **{chosen}**" in md
    assert "| respond | 3, 2 |" in md


def test_ties_on_the_test_motions_go_to_the_training_motions_left_out():
    rows = {
        "a": {"test": {"mean_over_labels": 0.9}, "train_left_out": {"mean_over_labels": 0.7}},
        "b": {"test": {"mean_over_labels": 0.9}, "train_left_out": {"mean_over_labels": 0.8}},
        "c": {"test": {"mean_over_labels": 0.8}, "train_left_out": {"mean_over_labels": 0.99}},
    }
    assert rb.choose(rows) == "b"
