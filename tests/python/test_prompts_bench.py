"""`mlct bench prompts`: its arithmetic on known inputs, the report files' round trip, and one real run
through the shipped ONNX models on a tiny corpus."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from mlct import SHIPPED_MODELS_DIR
from mlct.eval import prompts_bench as pb


def outcomes(rows: list[tuple[str, str, str, str]]) -> list[pb.Outcome]:
    """(prompt id, asked action, asked style, recognised) with seeds counted per prompt."""
    seen: dict[str, int] = {}
    out = []
    for pid, action, style, got in rows:
        out.append(pb.Outcome(pid, action, style, seen.get(pid, 0), got))
        seen[pid] = seen.get(pid, 0) + 1
    return out


KNOWN = outcomes(
    [
        ("p1", "kick", "normal", "kick"),
        ("p1", "kick", "normal", "punch"),
        ("p1", "kick", "normal", "punch"),
        ("p2", "walk", "elderly", "walk"),
        ("p2", "walk", "elderly", "walk"),
        ("p2", "walk", "elderly", "run"),
        ("p3", "bow", "sad", "bow"),
        ("p3", "bow", "sad", "walk"),
    ]
)


def test_summary_shares_per_label_per_style_and_confusions():
    s = pb.summarise(KNOWN)
    assert s["n"] == 8
    assert s["share"] == pytest.approx(4 / 8)
    assert s["per_label"] == {
        "bow": {"n": 2, "share": 0.5},
        "kick": {"n": 3, "share": pytest.approx(1 / 3)},
        "walk": {"n": 3, "share": pytest.approx(2 / 3)},
    }
    assert s["per_style"] == {
        "elderly": {"n": 3, "share": pytest.approx(2 / 3)},
        "normal": {"n": 3, "share": pytest.approx(1 / 3)},
        "sad": {"n": 2, "share": 0.5},
    }
    assert s["confusions"] == {"bow": {"walk": 1}, "kick": {"punch": 2}, "walk": {"run": 1}}
    assert list(s["confusions"]["kick"]) == ["punch"]
    assert s["per_prompt"] == {
        "p1": ["kick", "punch", "punch"],
        "p2": ["walk", "walk", "run"],
        "p3": ["bow", "walk"],
    }
    assert pb.labels_at_least(s, 0.5) == 2  # bow 0.5 and walk 0.67; kick 0.33 is below
    assert 0 < s["ci95"] < 0.5
    assert s["hits_per_prompt"] == {"p1": [1, 3], "p2": [2, 3], "p3": [1, 2]}


def test_paired_differences_resample_the_shared_prompts_together():
    a = pb.summarise(outcomes([("p1", "walk", "normal", "walk"), ("p2", "walk", "normal", "run")]))
    b = pb.summarise(outcomes([("p1", "walk", "normal", "walk"), ("p2", "walk", "normal", "walk")]))
    # resamples (p1, p1), (p1, p2), (p2, p2) differ by 0, 0.5 and 1
    assert pb.paired_difference(a, b) == (0.5, pytest.approx(0.5))
    assert pb.paired_difference(a, a) == (0.0, 0.0)
    other = pb.summarise(outcomes([("q1", "walk", "normal", "walk")]))
    with pytest.raises(ValueError, match="^the two rows share no prompt$"):
        pb.paired_difference(a, other)


def test_the_interval_resamples_prompts_not_seeds():
    # every prompt recognised alike on all its seeds: no spread; one always right and one always
    # wrong: a resample holds 0, 1 or 2 copies of the right one, so the 95% interval spans 0 to 1
    same = outcomes([(p, "walk", "normal", "walk") for p in ("a", "b", "c") for _ in range(4)])
    assert pb.prompt_bootstrap_ci95(same) == 0.0
    split = outcomes([("a", "walk", "normal", "walk")] * 5 + [("b", "walk", "normal", "run")] * 5)
    assert pb.prompt_bootstrap_ci95(split) == pytest.approx(0.5)


def test_confusions_list_the_most_frequent_miss_first():
    got = pb.confusions(outcomes([("a", "wave", "normal", x) for x in ("bye", "call", "call", "wave")]))
    assert list(got["wave"].items()) == [("call", 2), ("bye", 1)]


def test_summary_of_nothing_is_an_error():
    with pytest.raises(ValueError, match="^no generated motions to summarise$"):
        pb.summarise([])


def _row(share_hits: list[bool], name_set: str = "selection") -> dict:
    outs = outcomes([(f"p{i}", "walk", "normal", "walk" if h else "run") for i, h in enumerate(share_hits)])
    summary = pb.summarise(outs)
    return {
        "command": "mlct bench prompts",
        "measured": {
            "git_commit": "abc123def4567890",
            "git_dirty": False,
            "created": "2026-12-16T00:00:00+00:00",
        },
        "models": "public/models",
        "models_manifest_sha256": "f" * 64,
        "set": name_set,
        "set_file": f"tests/prompts/{name_set}.jsonl",
        "set_sha256": "e" * 64,
        "seeds": 1,
        "nfe": 2,
        "omega": 4.0,
        "k": 5,
        "evaluator": "runs/evaluator",
        "evaluator_sha256": "d" * 64,
        "seconds": {"walk": 4.2},
        "prompts": summary,
        "canonical": summary,
    }


def test_report_files_round_trip(tmp_path: Path):
    out = tmp_path / "bench" / "prompts"
    result = {"real_test": None, "rows": {"shipped / selection": _row([True, True, False, True])}}
    js, md = pb.write_result(result, out)
    assert json.loads(js.read_text()) == result
    text = md.read_text()
    ci = result["rows"]["shipped / selection"]["prompts"]["ci95"]
    assert f"| shipped / selection | selection | 4 x 1 | **0.750** ± {ci:.3f} | 1/1 | 0.750 | 1/1 |" in text
    assert "walk -> run 1" in text
    assert "never used to choose anything" in text
    assert text.startswith("# Does the model perform what people type? (`mlct bench prompts`)")


def test_add_keeps_other_rows_and_refuses_a_foreign_file(tmp_path: Path):
    out = tmp_path / "prompts"
    pb.write_result({"real_test": {"labelwise": None}, "rows": {"old": _row([True])}}, out)
    rows, real = pb.previous_result(pb.PromptBenchConfig(out=out, add=True))
    assert list(rows) == ["old"] and real == {"labelwise": None}
    assert pb.previous_result(pb.PromptBenchConfig(out=out, add=False)) == ({}, {})
    out.with_suffix(".json").write_text('{"something": 1}')
    with pytest.raises(
        ValueError, match=r"^--add: .*prompts\.json is not a `bench prompts` result; rerun without --add$"
    ):
        pb.previous_result(pb.PromptBenchConfig(out=out, add=True))


@pytest.fixture(scope="module")
def tiny_evaluator(tiny_corpus: Path, tmp_path_factory) -> Path:
    """An evaluator trained for one epoch on the tiny corpus (seconds): enough to embed motions."""
    from mlct.data.corpus import load_split, load_stats
    from mlct.eval.sentence import SentenceEmbedder
    from mlct.eval.train import TrainConfig, train_evaluator

    mean, std = load_stats(tiny_corpus)
    result = train_evaluator(
        load_split(tiny_corpus, "train"), load_split(tiny_corpus, "val"), mean, std,
        TrainConfig(epochs=1, patience=1), SentenceEmbedder(),
    )  # fmt: skip
    out = tmp_path_factory.mktemp("evaluator")
    result.evaluator.save(out)
    return out


def test_a_real_run_on_two_prompts_and_one_seed(tiny_corpus: Path, tiny_evaluator: Path, tmp_path: Path):
    from mlct.data.features import joints_to_features
    from mlct.eval.evaluator import load_evaluator
    from mlct.eval.prompts_bench import labelwise_labels
    from mlct.inference.onnx_pipeline import OnnxPipeline

    prompts = tmp_path / "two.jsonl"
    prompts.write_text(
        '{"id": "t1", "prompt": "a person bows politely", "action": "bow", "style": "normal"}\n'
        '{"id": "t2", "prompt": "someone waves the right hand", "action": "wave-right-hand", '
        '"style": "normal"}\n'
    )
    out = tmp_path / "bench" / "prompts"
    config = pb.PromptBenchConfig(
        prompt_set=str(prompts), data=tiny_corpus, evaluator=tiny_evaluator, out=out, seeds=1, k=3,
        command="mlct bench prompts --seeds 1",
    )  # fmt: skip
    js, md = pb.run_prompt_bench(config)
    result = json.loads(js.read_text())
    row = result["rows"][f"onnx {pb.display_path(SHIPPED_MODELS_DIR)}, labelwise recogniser / two"]
    assert row["recogniser"] == "labelwise" and row["k"] == 3
    assert set(result["real_test"]) == {"labelwise"}
    corpus = pb.load_corpus(tiny_corpus)
    actions = sorted(set(corpus.action_of[r.name] for r in corpus.train))
    assert row["prompts"]["n"] == 2 and row["seeds"] == 1
    assert set(row["prompts"]["per_prompt"]) == {"t1", "t2"}
    assert row["canonical"]["n"] == len(actions) and sorted(row["canonical"]["per_label"]) == actions
    got = {pid: labs[0] for pid, labs in row["prompts"]["per_prompt"].items()}
    assert row["prompts"]["share"] == ((got["t1"] == "bow") + (got["t2"] == "wave-right-hand")) / 2
    assert row["set_sha256"] == pb.file_sha256(prompts)
    assert row["models_manifest_sha256"] == pb.file_sha256(SHIPPED_MODELS_DIR / "manifest.json")
    # the recorded label is what the shipped pipeline and the recogniser give for seed 0 at the typical length
    pipeline = OnnxPipeline(SHIPPED_MODELS_DIR, threads=1)
    seconds = row["seconds"]["wave-right-hand"]
    joints = pipeline.generate("someone waves the right hand", 2, 4.0, seconds, 0).joints
    assert len(joints) == pipeline.frames_for(corpus.typical_seconds("wave-right-hand", pipeline.fps))
    evaluator = load_evaluator(tiny_evaluator)
    bank = evaluator.embed_motions([r.features for r in corpus.train])
    labels = np.array([corpus.action_of[r.name] for r in corpus.train])
    direct = labelwise_labels(evaluator.embed_motions([joints_to_features(joints)]), bank, labels, 3)
    assert direct.tolist() == [got["t2"]]
    assert "| onnx" in md.read_text() and "mlct bench prompts --seeds 1" in md.read_text()


def test_a_set_asking_for_labels_the_corpus_lacks_is_refused(
    tiny_corpus: Path, tiny_evaluator: Path, tmp_path: Path
):
    prompts = tmp_path / "kick.jsonl"
    prompts.write_text('{"id": "k1", "prompt": "kick a ball", "action": "kick", "style": "normal"}\n')
    config = pb.PromptBenchConfig(
        prompt_set=str(prompts), data=tiny_corpus, evaluator=tiny_evaluator, out=tmp_path / "p"
    )
    with pytest.raises(ValueError, match=f"^{tiny_corpus}: no training motions of kick asked by {prompts}; "):
        pb.run_prompt_bench(config)
    assert not (tmp_path / "p.json").exists()
