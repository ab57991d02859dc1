"""`mlct bench pairs`: is every (action, style) pair of the label table performed, per NFE and ω?

Each pair is generated from its anchor at its action's typical length for `seeds` seeds, at each NFE
of `nfes` (at ω) and each ω of `omegas` (at NFE), cleaned up as the product shows it, and recognised
by mlct.eval.recogniser. Reported: the share performed per pair (Wilson interval), per action and
overall (a bootstrap over pairs), over the actions with at least `common_clips` training clips, and
the variety of two seeds' latents. The ceiling (`--ae-run`): the real test motions and their
reconstructions through the same recogniser.
"""

from __future__ import annotations

import argparse
import json
import math
from collections import Counter, defaultdict
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mlct.config import add_config_arguments, config_from_args
from mlct.data.skeleton import FPS
from mlct.eval.report import write_bench_files

BOOTSTRAP = 1000
Z95 = 1.959963984540054


@dataclass(frozen=True)
class PairsBenchConfig:
    models: Path = Path("public/models")  # the shipped ONNX models (with the label table)
    run: Path | None = None  # a PyTorch stage-2 run instead (a training candidate; the same anchors)
    name: str = ""  # the row's name (default: the model's)
    data: Path = Path("data/bandai-hml")
    recogniser: Path = Path("runs/recogniser/recogniser.pkl")
    ae_run: Path | None = None  # the ceiling row: reconstructions of the real test motions
    latents: Path | None = None  # with ae_run, also a `mlct encode` file's test latents decoded
    out: Path = Path("bench/pairs")
    seeds: int = 4
    nfes: tuple[int, ...] = (1, 2, 4, 8)
    omegas: tuple[float, ...] = (0.0, 2.0, 4.0, 8.0)
    nfe: int = 2  # the ω sweep's NFE
    omega: float = 4.0  # the NFE sweep's ω
    cleanup: bool = True
    common_clips: int = 10
    add: bool = False  # keep the other rows of <out>.json (same settings)


def settings_of(config: PairsBenchConfig) -> list[tuple[int, float]]:
    """The (NFE, ω) settings measured: the NFE sweep at ω, then the ω sweep at NFE, each once."""
    out = [(n, config.omega) for n in config.nfes] + [(config.nfe, w) for w in config.omegas]
    return list(dict.fromkeys(out))


def setting_key(nfe: int, omega: float) -> str:
    return f"nfe{nfe}_omega{omega:g}"


def wilson(hits: int, n: int) -> tuple[float, float]:
    if n == 0:
        return (0.0, 1.0)
    p = hits / n
    den = 1 + Z95**2 / n
    mid = (p + Z95**2 / (2 * n)) / den
    half = Z95 * math.sqrt(p * (1 - p) / n + Z95**2 / (4 * n * n)) / den
    return (max(0.0, mid - half), min(1.0, mid + half))


def bootstrap_share(per_pair: list[tuple[int, int]], seed: int = 0) -> tuple[float, float, float]:
    """(share, low, high): hits / motions over the pairs, with a 95% bootstrap over pairs."""
    hits = np.array([h for h, _ in per_pair], float)
    n = np.array([m for _, m in per_pair], float)
    share = float(hits.sum() / n.sum())
    if len(per_pair) < 2:
        lo, hi = wilson(int(hits.sum()), int(n.sum()))
        return share, lo, hi
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, len(per_pair), (BOOTSTRAP, len(per_pair)))
    shares = hits[draws].sum(1) / n[draws].sum(1)
    lo, hi = np.quantile(shares, [0.025, 0.975])
    return share, float(lo), float(hi)


def summarise(pairs: list[tuple[str, str]], recognised: list[list[str]], train_clips: dict[str, int],
              common_clips: int) -> dict:
    """Shares per pair, per action, overall, over the common actions and per rare action.
    recognised[p]: the recognised actions of pair p's motions."""
    per_pair = {}
    by_action: dict[str, list[tuple[int, int]]] = defaultdict(list)
    confused: dict[str, Counter] = defaultdict(Counter)
    from mlct.eval.recogniser import performs

    for (action, style), got in zip(pairs, recognised, strict=True):
        hits = sum(performs(action, g) for g in got)
        lo, hi = wilson(hits, len(got))
        per_pair[f"{action}/{style}"] = {"hits": hits, "n": len(got), "share": hits / len(got),
                                         "ci": [lo, hi]}
        by_action[action].append((hits, len(got)))
        confused[action].update(g for g in got if not performs(action, g))
    actions = {}
    for a, rows in sorted(by_action.items()):
        share, lo, hi = bootstrap_share(rows)
        actions[a] = {"share": share, "ci": [lo, hi], "n": sum(m for _, m in rows), "pairs": len(rows),
                      "train_clips": train_clips.get(a, 0),
                      "recognised_instead": dict(confused[a].most_common(3))}
    everything = [r for rows in by_action.values() for r in rows]
    common = [r for a, rows in by_action.items() if train_clips.get(a, 0) >= common_clips for r in rows]
    overall = bootstrap_share(everything)
    out = {"pairs": per_pair, "actions": actions,
           "overall": {"share": overall[0], "ci": list(overall[1:]), "n": sum(m for _, m in everything)}}
    if common:
        c = bootstrap_share(common)
        worst = min((v["share"], a) for a, v in actions.items() if v["train_clips"] >= common_clips)
        out["common"] = {"share": c[0], "ci": list(c[1:]), "n": sum(m for _, m in common),
                         "worst_action": worst[1], "worst_share": worst[0]}
    return out


def latent_variety(latents: np.ndarray) -> float:
    """(S, P, n, d) latents of S seeds for P pairs -> mean over pairs and seed pairs of the RMS
    distance between two seeds' latents."""
    s = latents.shape[0]
    if s < 2:
        return 0.0
    flat = latents.reshape(s, latents.shape[1], -1).astype(np.float64)
    total, count = 0.0, 0
    for a in range(s):
        for b in range(a + 1, s):
            total += float(np.sqrt(((flat[a] - flat[b]) ** 2).mean(1)).mean())
            count += 1
    return total / count


def train_clip_counts(data: Path) -> dict[str, int]:
    """Distinct training clips per action (a clip's windows and its mirror count once)."""
    rows = json.loads((data / "labels.json").read_text(encoding="utf-8"))
    clips: dict[str, set] = defaultdict(set)
    for r in rows:
        if r.get("split") == "train" and r.get("action"):
            clips[r["action"]].add(r["clip"])
    return {a: len(c) for a, c in clips.items()}


def typical_lengths(data: Path, actions: list[str]) -> dict[str, int]:
    """Each action's median training length in frames, inside the generator's range (as
    labels.typical_frames, from labels.json alone: no motion is loaded)."""
    from mlct.inference.generate import SECONDS_RANGE

    rows = json.loads((data / "labels.json").read_text(encoding="utf-8"))
    frames: dict[str, list[int]] = defaultdict(list)
    for r in rows:
        if r.get("split") == "train" and r.get("action") in actions:
            frames[r["action"]].append(int(r["frames"]))
    lo, hi = int(np.ceil(SECONDS_RANGE[0] * FPS)), int(SECONDS_RANGE[1] * FPS)
    return {a: int(np.clip(round(float(np.median(frames[a]))), lo, hi)) for a in actions if frames[a]}


def ceiling_row(config: PairsBenchConfig, recogniser, train_clips: dict[str, int]) -> dict:
    """The autoencoder's reconstructions of the real test motions, and the real test motions
    themselves, through the recogniser (per action, the movement as the pairs count it)."""
    from mlct.data.corpus import load_split, load_stats
    from mlct.data.features import features_to_joints
    from mlct.eval.recogniser import performs
    from mlct.models.reconstruction import decode_latents, reconstruct
    from mlct.models.runs import load_autoencoder

    labels = {r["id"]: r["action"] for r in json.loads((config.data / "labels.json").read_text())}
    recs = [r for r in load_split(config.data, "test") if r.name in labels]
    truth = [labels[r.name] for r in recs]
    model, _ = load_autoencoder(config.ae_run)  # type: ignore[arg-type]
    mean, std = load_stats(config.data)
    rows, sources = {}, [("real test motions", [r.features for r in recs]),
                         (f"{config.ae_run} reconstructions", reconstruct(model, recs, mean, std))]
    if config.latents is not None:
        decoded = decode_latents(model, recs, "test", config.latents, mean, std)
        sources.append((f"{config.latents} decoded", decoded))
    for name, feats in sources:
        got, _ = recogniser.predict([features_to_joints(f, 22) for f in feats])
        hits = [performs(t, g) for g, t in zip(got, truth, strict=True)]
        per: dict[str, list[bool]] = defaultdict(list)
        for h, t in zip(hits, truth, strict=True):
            per[t].append(h)
        rows[name] = {a: float(np.mean(v)) for a, v in sorted(per.items())}
        rows[name]["overall"] = float(np.mean(hits))
    return rows


def _onnx_motions(pipe):
    """The ONNX models, one motion per call, as the browser runs them."""
    def generate(anchors: np.ndarray, frames: list[int], nfe: int, omega: float, seed: int):
        joints, z = zip(*(pipe.sample_from_embedding(e[None], nfe, omega, n / pipe.fps, seed)
                          for e, n in zip(anchors, frames, strict=True)), strict=True)
        return list(joints), np.stack(z)
    return generate


def _run_motions(run: Path):
    """A PyTorch stage-2 run (a training candidate), the pairs in one batch per seed."""
    from mlct.inference.generate import Generator

    gen = Generator(run, threads=2)

    def generate(anchors: np.ndarray, frames: list[int], nfe: int, omega: float, seed: int):
        res = gen.generate_from_embeddings(anchors, frames, nfe, omega, seed)
        return list(res.joints), res.latents
    return generate


def run_pairs_bench(config: PairsBenchConfig) -> list[Path]:
    from tqdm import tqdm

    from mlct.eval.recogniser import Recogniser
    from mlct.inference.cleanup import cleanup
    from mlct.inference.onnx_pipeline import OnnxPipeline, models_fingerprint

    prev = _previous(config)
    recogniser = Recogniser.load(config.recogniser)
    pipe = OnnxPipeline(config.models, threads=2)  # one motion per call, as the browser runs them
    table = pipe.labels
    if table is None:
        raise ValueError(f"{config.models}/manifest.json has no label table (mlct label-table): "
                         "its pairs are what `mlct bench pairs` generates")
    name = str(pipe.manifest.get("model", {}).get("name", config.models))
    generate = _onnx_motions(pipe)
    if config.run is not None:
        generate, name = _run_motions(config.run), config.run.name
    pairs = list(table.groups)
    train_clips = train_clip_counts(config.data)
    lengths = typical_lengths(config.data, sorted({a for a, _ in pairs}))
    pairs = [p for p in pairs if p[0] in lengths]
    anchors = table.anchors[[table.groups.index(p) for p in pairs]].astype(np.float32)
    frames = [lengths[a] for a, _ in pairs]
    row: dict[str, dict] = {}
    settings = settings_of(config)
    bar = tqdm(total=len(settings) * config.seeds, desc=f"bench pairs {name}", unit="seed")
    for nfe, omega in settings:
        recognised: list[list[str]] = [[] for _ in pairs]
        latents = []
        for seed in range(config.seeds):
            joints, z = generate(anchors, frames, nfe, omega, seed)
            got, _ = recogniser.predict([cleanup(j) for j in joints] if config.cleanup else list(joints))
            for k, g in enumerate(got):
                recognised[k].append(str(g))
            latents.append(z)
            bar.update(1)
        summary = summarise(pairs, recognised, train_clips, config.common_clips)
        summary["variety"] = latent_variety(np.stack(latents))
        summary["nfe"], summary["omega"] = nfe, omega
        row[setting_key(nfe, omega)] = summary
    bar.close()
    result = {
        "config": _settings(config) | {"recogniser": str(config.recogniser)},
        "train_clips": train_clips,
        "seconds": {a: n / FPS for a, n in lengths.items()},
        "rows": {config.name or name: row},
    }
    # Which files an ONNX row measured (mlct export --only quality copies only a matching row).
    result["fingerprints"] = {} if config.run else {config.name or name: models_fingerprint(pipe.manifest)}
    if config.ae_run is not None:
        result["ceiling"] = ceiling_row(config, recogniser, train_clips)
    if prev is not None:
        result["rows"] = prev["rows"] | result["rows"]
        result["fingerprints"] = prev.get("fingerprints", {}) | result["fingerprints"]
        result.setdefault("ceiling", prev.get("ceiling"))
    return write_bench_files(config.out, result, render_markdown(result))


def _settings(config: PairsBenchConfig) -> dict:
    return {"seeds": config.seeds, "nfes": list(config.nfes), "omegas": list(config.omegas),
            "nfe": config.nfe, "omega": config.omega, "cleanup": config.cleanup,
            "common_clips": config.common_clips}


def _previous(config: PairsBenchConfig) -> dict | None:
    js = config.out.with_suffix(".json")
    if not config.add or not js.exists():
        return None
    prev = json.loads(js.read_text(encoding="utf-8"))
    now = _settings(config)
    differ = [k for k, v in now.items() if prev["config"].get(k) != v]
    if differ:
        raise ValueError(f"--add: {js} was measured with other settings ({', '.join(differ)}); "
                         "rerun every row without --add, or match them")
    return prev


def _ci(v: dict) -> str:
    return f"{v['share']:.3f} [{v['ci'][0]:.3f}, {v['ci'][1]:.3f}]"


def render_markdown(result: dict) -> str:
    cfg = result["config"]
    lines = [
        "# Is every (action, style) pair performed? (`mlct bench pairs`)",
        "",
        f"Every pair of the label table, generated from its anchor at its action's typical length, "
        f"{cfg['seeds']} seeds, {'cleaned up' if cfg['cleanup'] else 'raw'}, recognised by the motion "
        f"recogniser ({cfg['recogniser']}; trained on real clips only, bench/recogniser.md). Share of "
        "motions showing the pair's action, with 95% intervals (a bootstrap over pairs). "
        f"**common**: the actions with at least {cfg['common_clips']} training clips. **variety**: "
        "mean RMS distance between two seeds' latents of one pair.",
        "",
    ]
    for name, row in result["rows"].items():
        lines += [f"## {name}", "",
                  "| NFE | ω | all pairs | common actions | worst common action | variety |",
                  "|---|---|---|---|---|---|"]
        for s in row.values():
            c = s.get("common")
            worst = f"{c['worst_action']} {c['worst_share']:.2f}" if c else "-"
            lines.append(f"| {s['nfe']} | {s['omega']:g} | {_ci(s['overall'])} | {_ci(c) if c else '-'} | "
                         f"{worst} | {s['variety']:.3f} |")
        default = row.get(setting_key(cfg["nfe"], cfg["omega"]))
        if default:
            lines += ["", f"Per action at NFE {cfg['nfe']}, ω {cfg['omega']:g} (training clips; what the "
                      "misses are recognised as):", "", "| action | clips | share | recognised instead |",
                      "|---|---|---|---|"]
            for a, v in sorted(default["actions"].items(), key=lambda kv: kv[1]["train_clips"]):
                instead = ", ".join(f"{b} {n}" for b, n in v["recognised_instead"].items()) or "-"
                lines.append(f"| {a} | {v['train_clips']} | {_ci(v)} | {instead} |")
        lines.append("")
    ceiling = result.get("ceiling")
    if ceiling:
        names = list(ceiling)
        actions = sorted({a for r in ceiling.values() for a in r if a != "overall"})
        lines += ["## The ceiling: real test motions and their reconstructions", "",
                  "| action | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
        for a in actions + ["overall"]:
            lines.append(f"| {a} | " + " | ".join(f"{ceiling[n][a]:.3f}" if a in ceiling[n] else "-"
                                                   for n in names) + " |")
        lines.append("")
    return "\n".join(lines)


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_config_arguments(p, PairsBenchConfig, skip=("cleanup", "common_clips"), helps={
        "models": "ONNX models with a label table",
        "run": "a PyTorch stage-2 run instead (its anchors: --models')",
        "name": "the row's name (default: the model's)", "recogniser": "fitted by `mlct bench recogniser`",
        "ae_run": "adds the ceiling: its reconstructions of the test motions",
        "latents": "with --ae-run: the ceiling also decodes this `mlct encode` file's test latents",
        "out": "writes <out>.json and <out>.md", "nfes": "the NFE sweep (at --omega)",
        "omegas": "the ω sweep (at --nfe)", "add": "keep <out>.json's other rows"})
    p.add_argument("--no-cleanup", action="store_true", help="recognise the raw decoded motions")


def run_args(args: argparse.Namespace) -> list[Path]:
    if args.seeds < 1:
        raise ValueError(f"--seeds must be at least 1, got {args.seeds}")
    return run_pairs_bench(config_from_args(PairsBenchConfig, args, cleanup=not args.no_cleanup))
