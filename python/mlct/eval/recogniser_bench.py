"""`mlct bench recogniser`: fit the motion recogniser on the real training clips and say how well
it knows each label -> runs/recogniser/recogniser.pkl, bench/recogniser.{json,md}.

Measured on the real test motions and random windows of them; the actions whose every clip is in
the training split by leaving a clip (or, for a single clip, a window and its mirror) out.
`--compare` scores both classifiers on the validation split, where the choice is made.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mlct.eval.recogniser import CLASSIFIERS as KINDS
from mlct.eval.recogniser import Recogniser, TrainingSet, fit_set, performs, random_windows, training_set
from mlct.eval.report import write_bench_files


@dataclass
class RealMotions:
    joints: list[np.ndarray]
    actions: list[str]
    styles: list[str]
    clips: list[str]
    windows: list[int]  # the window's index in its clip (a mirror has its original's)


def load_real(data: Path, split: str) -> RealMotions:
    from mlct.data.corpus import load_split
    from mlct.data.features import features_to_joints

    path = data / "labels.json"
    if not path.exists():
        raise FileNotFoundError(f"{path} is missing: the recogniser needs the labels of `mlct prepare-data`")
    labels = {r["id"]: r for r in json.loads(path.read_text(encoding="utf-8"))}
    recs = [r for r in load_split(data, split) if r.name in labels and labels[r.name].get("action")]
    return RealMotions(
        [features_to_joints(r.features, 22) for r in recs],
        [labels[r.name]["action"] for r in recs],
        [labels[r.name]["style"] for r in recs],
        [labels[r.name]["clip"] for r in recs],
        [int(labels[r.name].get("window", 0)) for r in recs],
    )


def per_label(predicted: np.ndarray, truth: list[str], same=lambda a, b: a == b) -> dict:
    hits: dict[str, list[bool]] = defaultdict(list)
    for p, t in zip(predicted, truth, strict=True):
        hits[t].append(bool(same(t, p)))
    out = {a: {"accuracy": float(np.mean(v)), "n": len(v)} for a, v in sorted(hits.items())}
    return {"overall": float(np.mean([h for v in hits.values() for h in v])),
            "mean_over_labels": float(np.mean([v["accuracy"] for v in out.values()])), "labels": out}


def score(rec: Recogniser, real: RealMotions, seed: int) -> dict:
    """Actions (the label itself, and the movement: SAME_MOVEMENT) and styles on the motions and
    on two random windows of each."""
    rng = np.random.default_rng(seed)
    keys = [f"{a}\t{s}" for a, s in zip(real.actions, real.styles, strict=True)]
    win, win_keys = random_windows(real.joints, keys, rng, 2)
    out = {}
    for name, joints, truth in (("motions", real.joints, keys), ("windows", win, win_keys)):
        actions, styles = rec.predict(joints)
        asked = [k.split("\t")[0] for k in truth]
        out[name] = {"action": per_label(actions, asked), "movement": per_label(actions, asked, performs),
                     "style": per_label(styles, [k.split("\t")[1] for k in truth])}
    return out


def holdout_groups(real: RealMotions, actions: list[str]) -> list[list[int]]:
    """The motions held out together: a clip (its windows and their mirrors) for an action with
    two clips or more, one window and its mirror for an action with a single clip."""
    clips: dict[str, set[str]] = defaultdict(set)
    for c, a in zip(real.clips, real.actions, strict=True):
        clips[a].add(c)
    groups: dict[tuple, list[int]] = defaultdict(list)
    for i, (c, a, w) in enumerate(zip(real.clips, real.actions, real.windows, strict=True)):
        if a in actions:
            groups[(c,) if len(clips[a]) > 1 else (c, w)].append(i)
    return [groups[k] for k in sorted(groups)]


def leave_one_out(train: RealMotions, data: TrainingSet, actions: list[str], kind: str, seed: int) -> dict:
    """For each hold-out group of `actions`: the action classifier fitted without its motions and
    their windows, asked about its motions and two random windows of each (movement, as the pairs
    bench counts it)."""
    hits: dict[str, list[bool]] = defaultdict(list)
    for held in holdout_groups(train, actions):
        keep = ~np.isin(data.source, held)
        rec = fit_set(TrainingSet(data.x[keep], data.actions[keep], data.styles[keep], data.source[keep]),
                      seed, kind, styles=False)
        joints = [train.joints[i] for i in held]
        truth = [train.actions[i] for i in held]
        win, win_truth = random_windows(joints, truth, np.random.default_rng(seed), 2)
        got, _ = rec.predict(joints + win)
        for g, t in zip(got, truth + win_truth, strict=True):
            hits[t].append(performs(t, g))
    return {a: {"accuracy": float(np.mean(v)), "n": len(v)} for a, v in sorted(hits.items())}


def run_recogniser_bench(
    data: Path, out: Path, model: Path, kind: str, compare: bool, seed: int
) -> list[Path]:
    train, test = load_real(data, "train"), load_real(data, "test")
    result: dict = {"config": {"data": str(data), "classifier": kind, "seed": seed, "model": str(model)}}
    data_set = training_set(train.joints, train.actions, train.styles, seed)
    if compare:
        val = load_real(data, "val")
        result["validation"] = {
            k: score(fit_set(data_set, seed, k, styles=False), val, seed)["motions"]["action"] for k in KINDS
        }
    rec = fit_set(data_set, seed, kind, fitted_on={"data": str(data), "train_motions": len(train.joints)})
    rec.save(model)
    result["test"] = score(rec, test, seed)
    untested = sorted(set(train.actions) - set(test.actions))
    result["left_out"] = leave_one_out(train, data_set, untested, kind, seed) if untested else {}
    result["train_clips"] = {a: len({c for c, b in zip(train.clips, train.actions, strict=True) if b == a})
                             for a in sorted(set(train.actions))}
    return write_bench_files(out, result, render_markdown(result))


def render_markdown(result: dict) -> str:
    test, left, clips = result["test"], result["left_out"], result["train_clips"]
    lines = [
        "# The motion recogniser (`mlct bench recogniser`)",
        "",
        f"Action and style from joints (mlct/eval/recogniser.py, {result['config']['classifier']}), fitted "
        "on the real training clips and their mirrors only. Accuracy on the real test motions and on two "
        "random windows of each (at least half the motion and 1.5 s): the label itself, and the movement "
        "(bye recognised as a one-hand wave, dash as a run: the same movements under dataset-2's names, "
        "recogniser.SAME_MOVEMENT), as `mlct bench pairs` counts it. For the actions with no test clip, "
        "leaving one training clip out (one window and its mirror where the action has one clip).",
        "",
        "| action | training clips | test motions: label / movement | test windows: label / movement "
        "| left out |",
        "|---|---|---|---|---|",
    ]

    def cell(kind: str, a: str) -> str:
        lab, mov = test[kind]["action"]["labels"], test[kind]["movement"]["labels"]
        return f"{lab[a]['accuracy']:.3f} / {mov[a]['accuracy']:.3f} ({lab[a]['n']})" if a in lab else "-"

    for a in sorted(clips, key=lambda x: clips[x]):
        out = f"{left[a]['accuracy']:.3f} ({left[a]['n']})" if a in left else "-"
        lines.append(f"| {a} | {clips[a]} | {cell('motions', a)} | {cell('windows', a)} | {out} |")
    for what in ("action", "movement", "style"):
        lines.append(f"| **{what}: all, mean over labels** | | "
                     + " | ".join(f"{test[k][what]['overall']:.3f}, {test[k][what]['mean_over_labels']:.3f}"
                                  for k in ("motions", "windows")) + " | |")
    if "validation" in result:
        lines += ["", "The choice of classifier, on the validation motions (action label):", "",
                  "| classifier | all | mean over labels |", "|---|---|---|"]
        for k, v in result["validation"].items():
            lines.append(f"| {k} | {v['overall']:.3f} | {v['mean_over_labels']:.3f} |")
    return "\n".join(lines) + "\n"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--data", type=Path, default=Path("data/bandai-hml"))
    p.add_argument("--out", type=Path, default=Path("bench/recogniser"), help="writes <out>.{json,md}")
    p.add_argument("--model", type=Path, default=Path("runs/recogniser/recogniser.pkl"),
                   help="where the fitted recogniser is saved (mlct bench pairs reads it)")
    p.add_argument("--classifier", choices=KINDS, default="small-network",
                   help="small-network: chosen on the validation split (bench/recogniser.md)")
    p.add_argument("--compare", action="store_true", help="also fit every classifier, scored on val")
    p.add_argument("--seed", type=int, default=0)


def run_args(args: argparse.Namespace) -> list[Path]:
    return run_recogniser_bench(args.data, args.out, args.model, args.classifier, args.compare, args.seed)
