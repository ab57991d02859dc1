"""`mlct bench actions`: is every action label performed? A per-label recognition table.

The corpus-level metrics (FID, R-precision) are dominated by the frequent labels: Bandai's
dataset-2 hand raises have ~440 clips, its dataset-1 gestures ~15 (kick and punch 2). This
benchmark asks the question of the stage-2 issue directly, per label: generate `samples` motions
from "a person <the label's first phrasing>" (the gallery's prompt) and recognise each with the
trained evaluator, two ways:

- kNN label: the majority action among the k nearest real training motions in the evaluator's
  motion space (a motion-to-motion action recogniser; the text side plays no part);
- text top-3: whether the asking prompt is among the 3 nearest of all labels' prompts.

Real motions of the test split (and of the train split, which holds the only clips of the
rarest labels) pass through the same recognisers as the reference. A kNN label recognises a real
training motion with that motion itself left out.

Two diagnostics come with every row: what each label's motions are recognised as instead (the
kNN labels' shares), and how many times the wrists swing (peaks of 5 cm or more, relative to the
pelvis). The swing count is the check that needs no learned recogniser: Bandai's real waves swing
6-8 times, its hand raises twice. It matters because the evaluator sees a motion's length, and the
lengths depend on the label (below): a raised hand held for a wave's 6.9 s is recognised as a wave
by the kNN, but it does not swing.

The motions are generated at one length (`seconds`, 4 s by default) or each at its label's
median training length (`seconds=None`, the CLI's `--seconds typical`): Bandai's lengths depend on
the label (a hand raise lasts 2.4 s, a wave 6.9 s, a punch 9.4 s), and a model trained on them
learns the pairing.

Autoencoder rows (`ae_runs`) recognise decode(encode(x)) of every real training motion, with x
itself left out of the neighbours: a label that its stage-1 reconstructions already lose cannot
be performed by a stage-2 model on those latents, whatever the denoiser learns.
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mlct.data.captions import ACTIONS
from mlct.eval.settings import BENCH_NFE, BENCH_OMEGA, BENCH_SECONDS


@dataclass(frozen=True)
class ActionBenchConfig:
    runs: tuple[tuple[str, Path], ...]  # (row name, stage-2 run directory)
    ae_runs: tuple[tuple[str, Path], ...] = ()  # (row name, stage-1 run directory)
    data: Path = Path("data/bandai-hml")
    evaluator: Path = Path("runs/evaluator")
    out: Path = Path("bench/actions")  # writes .json and .md
    samples: int = 10
    nfe: int = BENCH_NFE
    omega: float = BENCH_OMEGA
    seconds: float | None = BENCH_SECONDS  # None: each label at the median length of its training motions
    k: int = 5
    diffusion_steps: int = 50  # DDIM steps for latent-diffusion runs (nfe is consistency steps)
    add: bool = False  # keep <out>.json's rows of the runs not named here (settings must match)


def comparable_settings(config: ActionBenchConfig) -> dict:
    """The settings under which two `bench actions` results can share one table (the result's
    "config" is these plus the run names)."""
    return {
        "samples": config.samples,
        "nfe": config.nfe,
        "omega": config.omega,
        "seconds": config.seconds,
        "k": config.k,
        "diffusion_steps": config.diffusion_steps,
        "evaluator": str(config.evaluator),
    }


def previous_result(config: ActionBenchConfig) -> dict | None:
    """With `add`, the existing <out>.json that this run's rows join; a clear error when it was
    measured under other settings (its numbers would not compare with the new rows)."""
    js = config.out.with_suffix(".json")
    if not config.add or not js.exists():
        return None
    prev = json.loads(js.read_text(encoding="utf-8"))
    now = comparable_settings(config)
    differ = [f"{k}: {prev['config'].get(k)!r} there, {v!r} now" for k, v in now.items()
              if prev["config"].get(k) != v]
    if differ:
        raise ValueError(f"--add: {js} was measured with other settings ({'; '.join(differ)}); "
                         "rerun every row without --add, or match them")
    return prev


def merge_results(prev: dict, new: dict) -> dict:
    """`new` with `prev`'s rows (and run names) for the runs it did not measure; a run measured
    again keeps its place in the table."""
    rows = {n: new["rows"].get(n, r) for n, r in prev["rows"].items()}
    rows |= {n: r for n, r in new["rows"].items() if n not in rows}
    config = dict(new["config"])
    for key in ("runs", "ae_runs"):
        config[key] = prev["config"].get(key, {}) | new["config"][key]
    return new | {"config": config, "rows": rows}


def action_prompt(action: str) -> str:
    return f"a person {ACTIONS[action][0]}"


def knn_labels(
    query: np.ndarray, bank: np.ndarray, labels: np.ndarray, k: int, exclude_self: bool = False
) -> np.ndarray:
    """Majority label of the k nearest rows of `bank` (cosine) for every row of `query`; ties go
    to the nearest neighbour's label. With exclude_self, query i is bank row i and is skipped."""
    q = query / np.linalg.norm(query, axis=1, keepdims=True)
    b = bank / np.linalg.norm(bank, axis=1, keepdims=True)
    sim = q @ b.T
    if exclude_self:
        np.fill_diagonal(sim, -np.inf)
    near = np.argsort(-sim, axis=1)[:, :k]
    out = []
    for row in near:
        votes = Counter(labels[row].tolist())
        best = max(votes.values())
        out.append(next(labels[j] for j in row if votes[labels[j]] == best))
    return np.array(out)


def labelwise_labels(
    query: np.ndarray, bank: np.ndarray, labels: np.ndarray, k: int, exclude_self: bool = False
) -> np.ndarray:
    """The label whose own k nearest rows of `bank` are nearest on average (cosine), for every row
    of `query`; a label with fewer than k rows uses all of them. Unlike the majority of the k
    nearest, it can name a label with fewer than k motions (respond and punch have 2): the
    recogniser chosen on the real test motions (docs/RESULTS.md, "Text understanding").
    With exclude_self, query i is bank row i and is skipped."""
    q = query / np.linalg.norm(query, axis=1, keepdims=True)
    b = bank / np.linalg.norm(bank, axis=1, keepdims=True)
    sim = q @ b.T
    if exclude_self:
        np.fill_diagonal(sim, -np.inf)
    names = sorted(set(labels.tolist()))
    scores = np.full((len(q), len(names)), -np.inf)
    for j, name in enumerate(names):
        own = np.sort(sim[:, labels == name], axis=1)[:, ::-1]
        top = own[:, : min(k, own.shape[1])]
        finite = np.isfinite(top)
        count = finite.sum(axis=1)
        total = np.where(finite, top, 0.0).sum(axis=1)
        scores[:, j] = np.where(count > 0, total / np.maximum(count, 1), -np.inf)
    return np.array(names)[np.argmax(scores, axis=1)]


RECOGNISER_RULES = {"majority": knn_labels, "labelwise": labelwise_labels}


def recogniser_rule(rule: str) -> Callable[..., np.ndarray]:
    """The function of `rule`; a one-line error naming the known rules otherwise."""
    if rule not in RECOGNISER_RULES:
        raise ValueError(f"unknown recogniser {rule!r}; choose one of {', '.join(RECOGNISER_RULES)}")
    return RECOGNISER_RULES[rule]


def recognise_labels(
    query: np.ndarray, bank: np.ndarray, labels: np.ndarray, k: int, rule: str, exclude_self: bool = False
) -> np.ndarray:
    """`rule` (RECOGNISER_RULES) over the k nearest rows of `bank`."""
    return recogniser_rule(rule)(query, bank, labels, k, exclude_self)


SWING_PROMINENCE_M = 0.05  # a swing: a peak of a wrist coordinate standing 5 cm above its valleys


def wrist_positions(features: np.ndarray) -> np.ndarray:
    """(T, 2, 3): the left and right wrist relative to the pelvis, metres, from (T, F)
    un-normalised 22-joint HumanML3D-layout features."""
    from mlct.data.features import features_to_joints
    from mlct.data.skeleton import SMPL22

    joints = features_to_joints(features, SMPL22.num_joints)
    return joints[:, [SMPL22.index("l_wrist"), SMPL22.index("r_wrist")]] - joints[:, None, 0]


def wrist_swings(features: np.ndarray, prominence_m: float = SWING_PROMINENCE_M) -> int:
    """How many times a wrist swings: peaks (prominence >= 5 cm) of either wrist's x, y or z
    relative to the pelvis, the largest count of the six. Bandai's real waves give 6 or more,
    its hand raises 2."""
    from scipy.signal import find_peaks

    rel = wrist_positions(features)
    return max(len(find_peaks(rel[:, w, c], prominence=prominence_m)[0]) for w in range(2) for c in range(3))


def text_topk_hits(
    motion_emb: np.ndarray, prompt_emb: np.ndarray, asked: np.ndarray, k: int = 3
) -> np.ndarray:
    """Whether prompt `asked[i]` is among the k prompts nearest to motion i (cosine)."""
    m = motion_emb / np.linalg.norm(motion_emb, axis=1, keepdims=True)
    p = prompt_emb / np.linalg.norm(prompt_emb, axis=1, keepdims=True)
    top = np.argsort(-(m @ p.T), axis=1)[:, :k]
    return (top == asked[:, None]).any(1)


def typical_frames(records: list, label_of: dict[str, str], action: str) -> int:
    """The median length of a label's training motions, inside the generator's allowed range."""
    from mlct.data.skeleton import FPS
    from mlct.inference.generate import SECONDS_RANGE

    n = float(np.median([r.length for r in records if label_of[r.name] == action]))
    lo, hi = (int(np.ceil(SECONDS_RANGE[0] * FPS)), int(SECONDS_RANGE[1] * FPS))
    return int(np.clip(round(n), lo, hi))


def action_labels(data: Path) -> dict[str, str]:
    from mlct.data.corpus import read_labels

    labels = read_labels(data, "action")
    if labels is None:
        raise FileNotFoundError(
            f"{data / 'labels.json'} is missing: the actions bench needs the labels of `mlct prepare-data`"
        )
    return {k: v for k, v in labels.items() if v is not None}


def run_action_bench(config: ActionBenchConfig) -> list[Path]:
    from tqdm import tqdm

    from mlct.data.corpus import load_split, load_stats
    from mlct.data.skeleton import FPS
    from mlct.eval.evaluator import load_evaluator
    from mlct.inference.generate import Generator, seconds_to_frames

    prev = previous_result(config)  # before any work: a settings mismatch fails fast
    evaluator = load_evaluator(config.evaluator)
    label_of = action_labels(config.data)
    real: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    records = {}
    for split in ("train", "test"):
        records[split] = recs = [r for r in load_split(config.data, split) if r.name in label_of]
        emb = evaluator.embed_motions(
            [r.features for r in tqdm(recs, desc=f"embed real {split}", unit="motion")]
        )
        real[split] = (emb, np.array([label_of[r.name] for r in recs]))
    bank, bank_labels = real["train"]
    actions = sorted(a for a in set(bank_labels.tolist()) if a in ACTIONS)
    prompt_emb = evaluator.embed_texts([action_prompt(a) for a in actions])
    index = {a: i for i, a in enumerate(actions)}

    def score(
        emb: np.ndarray, asked: np.ndarray, feats: list[np.ndarray], exclude_self: bool = False
    ) -> dict[str, dict]:
        knn = knn_labels(emb, bank, bank_labels, config.k, exclude_self)
        swings = np.array([wrist_swings(f) for f in feats])
        keep = np.array([a in index for a in asked])
        hits = np.zeros(len(asked), bool)
        hits[keep] = text_topk_hits(emb[keep], prompt_emb, np.array([index[a] for a in asked[keep]]))
        out = {}
        for a in actions:
            m = asked == a
            if m.any():
                seen = Counter(knn[m].tolist()).most_common(3)
                out[a] = {
                    "n": int(m.sum()),
                    "knn": float((knn[m] == a).mean()),
                    "text_top3": float(hits[m].mean()),
                    "recognised_as": {b: n / int(m.sum()) for b, n in seen},
                    "wrist_swings": float(swings[m].mean()),
                }
        return out

    rows = {
        "real train (leave one out)": score(
            bank, bank_labels, [r.features for r in records["train"]], exclude_self=True
        ),
        "real test": score(*real["test"], [r.features for r in records["test"]]),
    }
    if config.ae_runs:
        from mlct.models.reconstruction import reconstruct
        from mlct.models.runs import load_autoencoder

        mean, std = load_stats(config.data)
        for name, ae_dir in config.ae_runs:
            model, _ = load_autoencoder(ae_dir)
            recon = reconstruct(model, records["train"], mean, std)
            rows[f"{name} recon (train, leave one out)"] = score(
                evaluator.embed_motions(recon), bank_labels, recon, exclude_self=True
            )
    lengths = [typical_frames(records["train"], label_of, a) for a in actions]
    if config.seconds is not None:
        lengths = [seconds_to_frames(config.seconds)] * len(actions)
    prompts = [action_prompt(a) for a in actions]
    for name, run in config.runs:
        gen = Generator(run)
        steps = config.nfe if gen.method == "consistency" else config.diffusion_steps
        feats: list[np.ndarray] = []
        asked: list[str] = []
        for seed in tqdm(range(config.samples), desc=f"generate {name}", unit="seed"):
            res = gen.generate(prompts, lengths, steps, config.omega, seed)
            feats += res.features
            asked += actions
        rows[name] = score(evaluator.embed_motions(feats), np.array(asked), feats)
    counts = {a: int((bank_labels == a).sum()) for a in actions}
    result = {
        "config": comparable_settings(config)
        | {
            "runs": {n: str(p) for n, p in config.runs},
            "ae_runs": {n: str(p) for n, p in config.ae_runs},
        },
        "train_motions": counts,
        "generated_seconds": {a: n / FPS for a, n in zip(actions, lengths, strict=True)},
        "prompts": dict(zip(actions, prompts, strict=True)),
        "rows": rows,
    }
    if prev is not None:
        result = merge_results(prev, result)
    config.out.parent.mkdir(parents=True, exist_ok=True)
    js, md = config.out.with_suffix(".json"), config.out.with_suffix(".md")
    js.write_text(json.dumps(result, indent=2))
    md.write_text(render_markdown(result))
    return [js, md]


def render_markdown(result: dict) -> str:
    cfg, rows, counts = result["config"], result["rows"], result["train_motions"]
    names = list(rows)
    per_label = cfg["seconds"] is None  # each label generated at its own typical length
    length = (
        "each label at the median length of its training motions (the seconds column)"
        if cfg["seconds"] is None
        else f"{cfg['seconds']} s"
    )
    lines = [
        "# Is every action performed? (`mlct bench actions`)",
        "",
        f"Per action label: {cfg['samples']} generated motions from the prompt "
        f'"a person <label\'s first phrasing>" (NFE {cfg["nfe"]}; latent-diffusion runs '
        f'{cfg.get("diffusion_steps", 50)} DDIM steps; omega {cfg["omega"]}, '
        f"{length}, seeds 0-{cfg['samples'] - 1}), recognised with the trained evaluator "
        f"({cfg['evaluator']}). **kNN**: share whose {cfg['k']} nearest real training motions "
        "(evaluator motion space) vote for the asked label. **txt3**: share for which the asked "
        "prompt is among the 3 nearest of all labels' prompts (chance 3/N). Real motions pass "
        "through the same recognisers (train: leave-one-out). '-' = no motion of that label in the split. "
        "**recon** rows: the autoencoder's reconstructions of the real training motions (the motion "
        "itself left out of the neighbours): what stage 1 keeps of each label.",
        "",
        f"| action | train motions | {'seconds | ' if per_label else ''}"
        + " | ".join(f"{n} kNN | {n} txt3" for n in names) + " |",
        "|---|---|" + ("---|" if per_label else "") + "---|---|" * len(names),
    ]
    for a in sorted(counts, key=lambda x: counts[x]):
        cells = [f"{result['generated_seconds'][a]:.2f}"] if per_label else []
        for n in names:
            s = rows[n].get(a)
            cells += [f"{s['knn']:.2f}", f"{s['text_top3']:.2f}"] if s else ["-", "-"]
        lines.append(f"| {a} | {counts[a]} | " + " | ".join(cells) + " |")
    means = []
    for n in names:
        vals = list(rows[n].values())
        means += [
            f"{np.mean([v['knn'] for v in vals]):.2f}",
            f"{np.mean([v['text_top3'] for v in vals]):.2f}",
        ]
    lead = "| **mean over labels** | | " + ("| " if per_label else "")
    lines.append(lead + " | ".join(f"**{m}**" for m in means) + " |")
    recognised = {n: sum(1 for v in rows[n].values() if v["knn"] >= 0.5) for n in names}
    lines += [
        "",
        "Labels recognised by kNN in at least half of the motions: "
        + ", ".join(f"{n} {recognised[n]}/{len(rows[n])}" for n in names)
        + ".",
        "",
    ]
    with_diag = [n for n in names if all("wrist_swings" in v for v in rows[n].values())]
    if with_diag:  # rows written before the diagnostics existed have neither
        lines += _diagnostics_markdown(rows, counts, with_diag)
    return "\n".join(lines)


def _diagnostics_markdown(rows: dict, counts: dict, names: list[str]) -> list[str]:
    lines = [
        "## Where the missing labels go",
        "",
        "For every label a row recognises in fewer than half of its motions: the kNN labels "
        "its motions received, with their shares.",
        "",
    ]
    for n in names:
        missed = [
            f"{a} -> " + ", ".join(f"{b} {share:.2f}" for b, share in v["recognised_as"].items())
            for a, v in sorted(rows[n].items(), key=lambda kv: counts[kv[0]])
            if v["knn"] < 0.5
        ]
        lines.append(f"- **{n}**: " + ("; ".join(missed) if missed else "none missing"))
    lines += [
        "",
        "## Wrist swings",
        "",
        f"Mean number of swings per motion: peaks of at least {100 * SWING_PROMINENCE_M:.0f} cm in "
        "either wrist's position relative to the pelvis (the largest count over the two wrists and "
        "three axes). Real waves swing 6-8 times and real hand raises twice; a generated wave that "
        "does not swing is a held hand raise, whatever the recogniser above says.",
        "",
        "| action | " + " | ".join(names) + " |",
        "|---|" + "---|" * len(names),
    ]
    for a in sorted(counts, key=lambda x: counts[x]):
        cells = [f"{rows[n][a]['wrist_swings']:.1f}" if a in rows[n] else "-" for n in names]
        lines.append(f"| {a} | " + " | ".join(cells) + " |")
    lines.append("")
    return lines


def _seconds_or_typical(text: str) -> float | None:
    if text == "typical":
        return None
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds or 'typical', got {text!r}") from None


def config_with_runs(cls: type, args: argparse.Namespace, **values: object):
    """A bench's config from its arguments, --run and --ae-run read as NAME=DIR; torch set to
    --threads."""
    import torch

    from mlct.config import config_from_args, run_mapping

    torch.set_num_threads(args.threads)
    runs = tuple(run_mapping(item) for item in args.run)
    ae_runs = tuple(run_mapping(item) for item in args.ae_run)
    return config_from_args(cls, args, runs=runs, ae_runs=ae_runs, **values)


def run_args(args: argparse.Namespace) -> list[Path]:
    return run_action_bench(config_with_runs(ActionBenchConfig, args))


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--run", nargs="+", required=True, metavar="NAME=DIR", help="stage-2 runs, e.g. ct_cpu=runs/ct_cpu"
    )
    p.add_argument(
        "--ae-run", nargs="*", default=[], metavar="NAME=DIR",
        help="stage-1 runs whose reconstructions of the training motions get a row each",
    )  # fmt: skip
    p.add_argument("--data", type=Path, default=Path("data/bandai-hml"))
    p.add_argument("--evaluator", type=Path, default=Path("runs/evaluator"))
    p.add_argument("--out", type=Path, default=Path("bench/actions"), help="writes <out>.json and <out>.md")
    p.add_argument("--samples", type=int, default=10, help="generated motions per label (seeds 0..N-1)")
    p.add_argument("--nfe", type=int, default=BENCH_NFE)
    p.add_argument("--omega", type=float, default=BENCH_OMEGA)
    p.add_argument(
        "--seconds", type=_seconds_or_typical, default=BENCH_SECONDS,
        help="length of every generated motion, or 'typical': each label at its training median",
    )  # fmt: skip
    p.add_argument("--diffusion-steps", type=int, default=50, help="DDIM steps for latent-diffusion runs")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads (1 leaves the other cores free)")
    p.add_argument(
        "--add", action="store_true",
        help="keep the rows of <out>.json for the runs not named here (its settings must match)",
    )  # fmt: skip
