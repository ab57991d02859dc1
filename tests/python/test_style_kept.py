"""mlct.eval.style_kept: the evaluator's choice among an action's own styles, on synthetic embeddings."""

from __future__ import annotations

import numpy as np
import pytest

from mlct.eval.style_kept import StyleChoice, kept_share


def _choice() -> StyleChoice:
    e = np.eye(4)
    return StyleChoice.build(
        {
            ("walk", "normal"): np.stack([e[0], e[0] + 0.1 * e[1]]),
            ("walk", "elderly"): np.stack([e[1]]),
            ("walk", "active"): np.stack([e[2], e[2]]),
            ("bow", "normal"): np.stack([e[3]]),  # one style: never counted
        }
    )


def test_prototypes_are_unit_means_and_one_style_actions_are_left_out():
    choice = _choice()
    assert choice.styles == {"walk": ["active", "elderly", "normal"]}
    np.testing.assert_allclose(np.linalg.norm(choice.prototypes["walk"], axis=1), 1.0)
    assert choice.choose("walk", np.array([[0.9, 0.2, 0, 0], [0, 0, 3.0, 0], [0.1, 1.0, 0, 0]])) == [
        "normal",
        "active",
        "elderly",
    ]


def test_kept_share_counts_the_asked_style_per_action_with_its_chance():
    choice = _choice()
    asked = [("walk", "normal"), ("walk", "elderly"), ("walk", "active"), ("bow", "normal")]
    motions = np.array([[1.0, 0, 0, 0], [1.0, 0, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]])
    result = kept_share(choice, asked, motions)
    assert result["n"] == 3  # bow has one style
    assert result["kept"] == pytest.approx(2 / 3)
    assert result["chance"] == pytest.approx(1 / 3)
    assert result["per_action"] == {
        "walk": {"n": 3, "kept": pytest.approx(2 / 3), "chance": pytest.approx(1 / 3)}
    }


def test_an_unknown_prompt_set_fails_before_any_model_is_read(tmp_path):
    from pathlib import Path

    from mlct.eval.style_kept import run

    missing = tmp_path / "none"  # no models, corpus or evaluator: the set is checked first
    with pytest.raises(FileNotFoundError, match="prompt set .*nosuch.jsonl does not exist; name one of"):
        run(missing, missing, missing, threads=1, prompt_set="nosuch")
    assert not Path(missing).exists()
