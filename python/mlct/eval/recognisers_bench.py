"""`mlct bench-recognisers`: which motion recogniser names real motions' actions best?
-> bench/recognisers.{json,md}

`mlct bench-prompts` and `mlct bench-actions` say what action a generated motion performs by
comparing its evaluator embedding with the real training motions'. An instrument is judged on
what it measures: real motions, whose action is known. Every rule of
mlct.eval.actions.RECOGNISER_RULES is run at several k on

  - the real test motions, against the training motions (the check that decides), and
  - every real training motion with itself left out of the bank (the only check for the labels
    without a test motion; optimistic, because the evaluator was trained on these motions).

The choice: the highest mean over labels on the test motions (a label with 2 test motions weighs
as much as one with 88), ties broken by the same mean on the training motions left out. Only real
motions are read: no generated motion and no prompt set takes part in the choice.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from mlct.eval.actions import RECOGNISER_RULES, recognise_labels

KS = (1, 3, 5)


def per_label(truth: np.ndarray, seen: np.ndarray) -> dict[str, dict]:
    out = {}
    for a in sorted(set(truth.tolist())):
        own = truth == a
        out[a] = {"share": float(np.mean(seen[own] == a)), "n": int(own.sum())}
    return out


def summary(truth: np.ndarray, seen: np.ndarray) -> dict:
    labels = per_label(truth, seen)
    shares = [v["share"] for v in labels.values()]
    return {
        "share": float(np.mean(seen == truth)),
        "mean_over_labels": float(np.mean(shares)),
        "labels_at_least_0.6": sum(s >= 0.6 for s in shares),
        "labels": len(shares),
        "per_label": labels,
    }


def score_rules(
    bank: np.ndarray, bank_labels: np.ndarray, test: np.ndarray, test_labels: np.ndarray, ks=KS
) -> dict[str, dict]:
    """Every rule at every k: its summaries on the test motions and on the training motions left out."""
    rows = {}
    for rule in RECOGNISER_RULES:
        for k in ks:
            rows[f"{rule} k={k}"] = {
                "rule": rule,
                "k": k,
                "test": summary(test_labels, recognise_labels(test, bank, bank_labels, k, rule)),
                "train_left_out": summary(
                    bank_labels, recognise_labels(bank, bank, bank_labels, k, rule, exclude_self=True)
                ),
            }
    return rows


def choose(rows: dict[str, dict]) -> str:
    def rank(name: str) -> tuple[float, float]:
        return rows[name]["test"]["mean_over_labels"], rows[name]["train_left_out"]["mean_over_labels"]

    return max(rows, key=rank)


def run(data: Path, evaluator_dir: Path) -> dict:
    from mlct.eval.evaluator import load_evaluator
    from mlct.eval.prompts_bench import file_sha256, load_corpus
    from mlct.eval.report import provenance

    corpus = load_corpus(data)
    if not corpus.test:
        raise ValueError(f"{data}: no labelled test motions; the recognisers are chosen on them")
    evaluator = load_evaluator(evaluator_dir)
    bank = evaluator.embed_motions([r.features for r in corpus.train])
    test = evaluator.embed_motions([r.features for r in corpus.test])
    bank_labels = np.array([corpus.action_of[r.name] for r in corpus.train])
    test_labels = np.array([corpus.action_of[r.name] for r in corpus.test])
    rows = score_rules(bank, bank_labels, test, test_labels)
    return {
        "measured": provenance(),
        "data": str(data),
        "evaluator": str(evaluator_dir),
        "evaluator_sha256": file_sha256(evaluator_dir / "evaluator.pt"),
        "train_motions": len(corpus.train),
        "test_motions": len(corpus.test),
        "rows": rows,
        "chosen": choose(rows),
    }


def markdown(result: dict) -> str:
    rows, chosen = result["rows"], result["chosen"]
    lines = [
        "# Which recogniser names real motions' actions? (`mlct bench-recognisers`)",
        "",
        f"Evaluator {result['evaluator']} (sha256 {result['evaluator_sha256'][:12]}); "
        f"{result['train_motions']} training and {result['test_motions']} test motions of {result['data']}; "
        f"commit {result['measured']['git_commit'][:12]}, {result['measured']['created']}.",
        "",
        "Each rule looks at the real training motions nearest a motion in the evaluator's motion space: "
        "**majority**, the label most of the k nearest carry (ties: the nearest's); **labelwise**, the "
        "label whose own k nearest motions are nearest on average (all of them for a label with fewer "
        "than k). Real test motions against the training motions decide (mean over their labels); "
        "the training motions, each left out of the bank, are the only check of the labels without a "
        "test motion, and an optimistic one (the evaluator was trained on them).",
        "",
        "| rule | test: share | test: mean over labels | test: labels >= 0.6 | train left out: share | "
        "train left out: mean over labels | train left out: labels >= 0.6 |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, r in rows.items():
        t, o = r["test"], r["train_left_out"]
        mark = "**" if name == chosen else ""
        lines.append(
            f"| {mark}{name}{mark} | {t['share']:.3f} | {mark}{t['mean_over_labels']:.3f}{mark} | "
            f"{t['labels_at_least_0.6']}/{t['labels']} | {o['share']:.3f} | {o['mean_over_labels']:.3f} | "
            f"{o['labels_at_least_0.6']}/{o['labels']} |"
        )
    lines += ["", f"Chosen: **{chosen}**, the recogniser of `mlct bench-prompts`.", "", "## Per label", ""]
    names = list(rows)
    labels = sorted(rows[names[0]]["train_left_out"]["per_label"])
    lines += [
        "Test share / training share left out ('-': no test motion); n = test, training motions.",
        "",
        "| action | n | " + " | ".join(names) + " |",
        "|---|---|" + "---|" * len(names),
    ]
    for a in labels:
        first = rows[names[0]]
        n_test = first["test"]["per_label"].get(a, {}).get("n", 0)
        cells = []
        for n in names:
            t = rows[n]["test"]["per_label"].get(a)
            o = rows[n]["train_left_out"]["per_label"][a]
            cells.append(f"{t['share']:.2f}" if t else "-")
            cells[-1] += f" / {o['share']:.2f}"
        n_train = first["train_left_out"]["per_label"][a]["n"]
        lines.append(f"| {a} | {n_test}, {n_train} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _cmd(args: argparse.Namespace) -> int:
    from mlct.eval.report import write_json

    result = run(Path(args.data), Path(args.evaluator))
    out = Path(args.out)
    write_json(out.with_suffix(".json"), result)
    out.with_suffix(".md").write_text(markdown(result), encoding="utf-8")
    print(f"chosen: {result['chosen']}; wrote {out.with_suffix('.json')} and {out.with_suffix('.md')}")
    return 0


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "bench-recognisers",
        help="which motion recogniser names real motions' actions best -> bench/recognisers.{json,md}",
        description="See python/mlct/eval/recognisers_bench.py.",
    )
    p.add_argument("--data", default="data/bandai-hml")
    p.add_argument("--evaluator", default="runs/evaluator")
    p.add_argument("--out", default="bench/recognisers", help="writes <out>.json and <out>.md")
    p.set_defaults(func=_cmd)
