"""mlct.inference.understanding: the label table and what it makes of an embedding."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mlct.inference.understanding import (
    build_table,
    table_from_manifest,
    table_to_manifest,
    understand,
    unit,
)

MODELS = Path(__file__).resolve().parents[2] / "public" / "models"


def toy_table(margin: float = 0.0, style_weight: float = 0.5):
    rng = np.random.default_rng(0)
    axes = np.eye(8)
    rows, captions, actions, styles = [], [], [], []
    for a, action in enumerate(("walk", "wave")):
        for s, style in enumerate(("normal", "happy")):
            for k in range(3):
                rows.append(axes[a] + 0.6 * axes[2 + s] + 0.05 * rng.standard_normal(8))
                captions.append(f"{action} {style} {k}")
                actions.append(action)
                styles.append(style)
    return build_table(np.stack(rows), captions, actions, styles, margin, 0.5, style_weight)


def test_build_table_groups_prototypes_and_anchors():
    t = toy_table()
    assert t.actions == ["walk", "wave"]
    assert t.groups == [("walk", "happy"), ("walk", "normal"), ("wave", "happy"), ("wave", "normal")]
    assert np.allclose(np.linalg.norm(t.action_prototypes, axis=1), 1, atol=1e-6)
    for (action, style), caption in zip(t.groups, t.example_captions, strict=True):
        assert caption.startswith(f"{action} {style} ")  # a caption of the pair itself
    # style_weight 0: every pair's anchor is its action's prototype; 1: the pair's own prototype
    t0, t1 = toy_table(style_weight=0.0), toy_table(style_weight=1.0)
    for g, (action, _) in enumerate(t0.groups):
        assert np.allclose(t0.anchors[g], t0.action_prototypes[t0.actions.index(action)], atol=1e-6)
    assert np.allclose(t1.anchors, t1.group_prototypes, atol=1e-6)
    assert np.allclose(np.linalg.norm(t.anchors, axis=1), 1, atol=1e-6)


def test_understand_picks_action_then_style():
    t = toy_table()
    q = np.eye(8)[1] + 0.6 * np.eye(8)[3]  # wave, happy
    u = understand(q, t)
    assert u.action == "wave" and u.style[0] == "happy"
    assert [a for a, _ in u.actions] == ["wave", "walk"]
    assert u.actions[0][1] > u.actions[1][1]
    assert np.array_equal(u.conditioning, t.anchors[u.group][None])
    assert u.conditioning.dtype == np.float32 and u.known


def test_an_action_chosen_elsewhere_comes_first_and_keeps_the_style_step():
    t = toy_table()
    q = np.eye(8)[1] + 0.6 * np.eye(8)[3]  # wave, happy by the prototypes
    u = understand(q, t, action="walk")
    assert [a for a, _ in u.actions] == ["walk", "wave"] and u.style[0] == "happy"
    assert t.groups[u.group] == ("walk", "happy")
    assert np.array_equal(u.conditioning, t.anchors[u.group][None])
    same, plain = understand(q, t, action="wave"), understand(q, t)  # the action it would choose anyway
    assert same.group == plain.group and same.actions == plain.actions
    with pytest.raises(ValueError, match="'jump' is not in the label table"):
        understand(q, t, action="jump")


def test_style_margin_prefers_normal():
    q = np.eye(8)[0] + 0.62 * np.eye(8)[2] + 0.58 * np.eye(8)[3]  # walk, barely happy
    assert understand(q, toy_table(0.0)).style[0] == "normal"
    q = np.eye(8)[0] + 0.58 * np.eye(8)[2] + 0.62 * np.eye(8)[3]
    assert understand(q, toy_table(0.0)).style[0] == "happy"
    assert understand(q, toy_table(0.5)).style[0] == "normal"


def test_far_prompt_is_not_known():
    u = understand(np.eye(8)[7], toy_table())
    assert not u.known and u.similarity < 0.5


def test_manifest_round_trip_is_float16():
    t = toy_table()
    back = table_from_manifest(json.loads(json.dumps(table_to_manifest(t))))
    assert back.groups == t.groups and back.example_captions == t.example_captions
    assert np.allclose(back.anchors, t.anchors, atol=1e-3)
    assert np.array_equal(back.anchors, t.anchors.astype(np.float16).astype(np.float32))


def test_damaged_entry_is_one_clear_error():
    entry = table_to_manifest(toy_table())
    entry["anchors"]["shape"] = [3, 8]
    with pytest.raises(ValueError, match="'understanding' entry is damaged.*mlct label-table"):
        table_from_manifest(entry)
    with pytest.raises(ValueError, match="damaged"):
        table_from_manifest({"actions": []})


def test_the_classifier_ranks_the_actions_and_round_trips():
    from dataclasses import replace

    t = toy_table()
    q = np.eye(8)[1] + 0.6 * np.eye(8)[3]  # wave, happy by the prototypes
    weights = np.zeros((2, 8), np.float32)
    weights[0, 3] = 2.0  # the classifier reads axis 3 as walking
    with_clf = replace(t, action_weights=weights, action_bias=np.array([0.0, 0.5]))
    u = understand(q, with_clf)
    assert [a for a, _ in u.actions] == ["walk", "wave"]  # logits 1.03 against 0.5
    # the similarities shown stay cosines to the prototypes
    assert u.actions == [(a, s) for a, s in reversed(understand(q, t).actions)]
    assert with_clf.groups[u.group] == ("walk", "happy") and understand(q, t).action == "wave"
    _classifier_round_trips(t, with_clf, "action", q, u.group)


def test_the_pair_classifier_picks_the_style_unless_the_wording_is_a_training_captions():
    from dataclasses import replace

    t = toy_table()
    q = np.eye(8)[1] + 0.6 * np.eye(8)[3]  # wave, happy by the prototypes
    weights = np.zeros((4, 8), np.float32)
    weights[3, 1] = 3.0  # the classifier reads axis 1 as (wave, normal)
    with_clf = replace(t, pair_weights=weights, pair_bias=np.array([0.0, 0.0, 0.5, 0.0]))
    u = understand(q, with_clf)
    assert with_clf.groups[u.group] == ("wave", "normal")  # logit 3 / |q| = 2.57 against 0.5
    assert understand(q, t).style[0] == "happy"
    # the action step is untouched, the similarity is the chosen pair's cosine
    assert u.actions == understand(q, t).actions
    assert u.similarity == pytest.approx(float(t.group_prototypes[u.group] @ unit(q)))
    assert np.array_equal(u.conditioning, t.anchors[u.group][None])
    # among the recognised action's pairs only: a walking prompt keeps a walking pair
    walking = understand(np.eye(8)[0] + 0.6 * np.eye(8)[3], with_clf)
    assert with_clf.groups[walking.group][0] == "walk"
    # at or above own_from the prompt is worded like a training caption: its nearest pair, own embedding
    own = understand(q, replace(with_clf, own_from=0.5))
    assert own.own and own.style[0] == "happy"
    assert np.array_equal(own.conditioning, q.astype(np.float32)[None])
    _classifier_round_trips(t, with_clf, "pair", q, u.group)


def _classifier_round_trips(plain, with_clf, what: str, q: np.ndarray, group: int) -> None:
    """The `what` ("action" or "pair") classifier survives the manifest, is absent from a table
    without it, and a damaged or half one is refused."""
    from dataclasses import replace

    key = f"{what}_classifier"
    weights, bias = getattr(with_clf, f"{what}_weights"), getattr(with_clf, f"{what}_bias")
    entry = json.loads(json.dumps(table_to_manifest(with_clf)))
    assert entry[key]["bias"] == [float(b) for b in bias]
    back = table_from_manifest(entry)
    assert np.array_equal(getattr(back, f"{what}_weights"), weights) and understand(q, back).group == group
    assert key not in table_to_manifest(plain)
    entry[key]["bias"] = [0.0]
    with pytest.raises(ValueError, match=f"damaged .*the {what} classifier's shape"):
        table_from_manifest(entry)
    with pytest.raises(ValueError, match=f"the {what} classifier needs both weights and bias"):
        replace(plain, **{f"{what}_weights": weights})


def test_fitted_pair_classifier_reads_the_styles():
    from mlct_export.label_table import fit_pair_classifier

    t = toy_table()
    rng = np.random.default_rng(2)
    pairs = [g for g in range(4) for _ in range(15)]
    # sentences whose style sits on axes 4-5 (happy, normal) where the prototypes put it on 2-3
    axes = np.eye(8)
    labels = [t.groups[g] for g in pairs]
    emb = np.stack([axes[t.actions.index(a)] + axes[4 if s == "happy" else 5] for a, s in labels])
    emb += 0.1 * rng.standard_normal((60, 8))
    fitted = fit_pair_classifier(t, emb, pairs)
    assert fitted.pair_weights.shape == (4, 8) and fitted.pair_bias.shape == (4,)
    u = understand(np.eye(8)[1] + np.eye(8)[4], fitted)
    assert u.action == "wave" and u.style[0] == "happy"
    assert understand(np.eye(8)[1] + np.eye(8)[5], fitted).style[0] == "normal"
    with pytest.raises(ValueError, match="every \\(action, style\\) pair of the table needs sentences"):
        fit_pair_classifier(t, emb[:45], pairs[:45])


def test_fitted_classifier_reads_the_grammar_sentences():
    from mlct_export.label_table import fit_action_classifier, grammar_sentences

    t = toy_table()
    with pytest.raises(Exception, match="no phrasings for action 'walk'|no phrasings"):
        grammar_sentences(t)  # toy labels the grammar does not know
    rng = np.random.default_rng(1)
    labels = ["walk"] * 20 + ["wave"] * 20
    emb = np.stack([np.eye(8)[3 if a == "walk" else 4] for a in labels]) + 0.1 * rng.standard_normal((40, 8))
    fitted = fit_action_classifier(t, emb, labels)
    assert understand(np.eye(8)[1] + np.eye(8)[3], fitted).action == "walk"  # the prototypes say wave
    with pytest.raises(ValueError, match="sentences name actions the table lacks: \\['jump'\\]"):
        fit_action_classifier(t, emb, labels[:-1] + ["jump"])
    with pytest.raises(ValueError, match="every action of the table needs sentences"):
        fit_action_classifier(t, emb[:20], labels[:20])


def test_wrong_embedding_size():
    with pytest.raises(ValueError, match="embedding has 5 values; the label table expects 8"):
        understand(np.ones(5), toy_table())


def test_shipped_pipeline_runs_on_the_anchor():
    from mlct.inference.onnx_pipeline import OnnxPipeline

    pipe = OnnxPipeline(MODELS, threads=1)
    assert pipe.labels is not None and len(pipe.labels.actions) == 24
    res = pipe.generate("a boxer throws fast jabs", 2, 4.0, 2.0, 0)
    assert res.understanding is not None and res.understanding.action == "punch"
    assert np.array_equal(res.embedding, pipe.labels.anchors[res.understanding.group][None])
    raw = pipe.generate("a boxer throws fast jabs", 2, 4.0, 2.0, 0, understood=False)
    assert raw.understanding is None
    assert np.allclose(unit(raw.embedding), unit(pipe.embed("a boxer throws fast jabs")), atol=1e-6)
    blank = pipe.generate("   ", 1, 4.0, 1.0, 0)
    assert blank.unconditional and blank.understanding is None


def test_anchor_choice_keeps_the_most_style_the_action_survives():
    from mlct_export.anchor_calibration import CANDIDATES, choose

    # the typical caption loses the action; of those within one motion of 8 of the best, most style
    shares = {
        "typical caption": (0.25, 1.0),
        "style 1": (0.875, 0.5),
        "style 0.5": (1.0, 0.375),
        "style 0.25": (1.0, 0.5),
        "action prototype": (1.0, 0.0),
    }
    assert choose(shares, 0.125) == "style 1"  # earlier on the tie in style with "style 0.25"
    assert choose(shares, 0.0) == "style 0.25"
    assert choose({c: (1.0, 0.0) for c in CANDIDATES}, 0.125) == "typical caption"


def test_anchor_candidates_run_from_the_pair_to_the_action():
    from mlct_export.anchor_calibration import candidates

    t = toy_table()
    typical = np.ones(8) / np.sqrt(8)
    c = candidates(t, 0, typical)
    assert np.allclose(c["typical caption"], typical)
    assert np.allclose(c["style 1"], t.group_prototypes[0], atol=1e-6)
    assert np.allclose(c["action prototype"], t.action_prototypes[t.actions.index(t.groups[0][0])], atol=1e-6)
    sims = [
        float(c[k] @ t.group_prototypes[0])
        for k in ("style 1", "style 0.5", "style 0.25", "action prototype")
    ]
    assert sims == sorted(sims, reverse=True)


def test_a_prompt_worded_like_the_captions_keeps_its_own_embedding():
    t = toy_table()
    q = np.eye(8)[1] + 0.6 * np.eye(8)[3]  # wave, happy: similarity ~0.99 to its pair
    from dataclasses import replace

    near = understand(q, replace(t, own_from=0.9))
    assert near.own and np.array_equal(near.conditioning, q.astype(np.float32)[None])
    far = understand(q, replace(t, own_from=1.01))
    assert not far.own and np.array_equal(far.conditioning, t.anchors[far.group][None])
    assert not understand(q, t).own  # no own_from: always the anchor
    back = table_from_manifest(json.loads(json.dumps(table_to_manifest(replace(t, own_from=0.9)))))
    assert back.own_from == 0.9
    assert "own_from" not in table_to_manifest(t)


def test_classifier_only_needs_a_table(tmp_path):
    from mlct_export.label_table import refresh_label_table

    (tmp_path / "manifest.json").write_text(json.dumps({"name": "x"}))
    with pytest.raises(ValueError, match="has no label table to add a classifier to: run `mlct label-table`"):
        refresh_label_table(tmp_path, tmp_path, classifier_only=True)
    with pytest.raises(FileNotFoundError, match="manifest.json is missing"):
        refresh_label_table(tmp_path / "none", tmp_path, classifier_only=True)


def test_shipped_table_has_its_classifiers_and_follows_them():
    entry = json.loads((MODELS / "manifest.json").read_text())["understanding"]
    table = table_from_manifest(entry)
    assert table.action_weights is not None and table.action_weights.shape == (len(table.actions), 384)
    q = unit(np.random.default_rng(3).standard_normal(384))
    u = understand(q, table)
    logits = table.action_weights.astype(np.float64) @ q + table.action_bias
    assert u.action == table.actions[int(np.argmax(logits))]
    assert table.pair_weights is not None and table.pair_weights.shape == (len(table.groups), 384)
    pairs = table.pair_weights.astype(np.float64) @ q + table.pair_bias
    own_action = [g for g, (a, _) in enumerate(table.groups) if a == u.action]
    assert not u.own and u.group == max(own_action, key=lambda g: pairs[g])
