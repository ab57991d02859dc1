"""`mlct bench styles`: wrist swings (mlct.eval.labels.wrist_swings) of action labels, style by
style, for every stage of the chain: the real training motions of each (label, style), each
autoencoder's reconstructions of them, and each stage-2 run's samples for "a person <label> <style>"
at the label's median length (the normal style also gets the style-less prompt). Why: docs/RESULTS.md.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mlct.data.captions import ACTIONS, STYLES
from mlct.eval.labels import action_prompt, corpus_labels, feature_swings, typical_frames
from mlct.eval.report import markdown_table, write_bench_files
from mlct.eval.settings import BENCH_NFE, BENCH_OMEGA

WAVES = ("wave-both-hands", "wave-left-hand", "wave-right-hand")


@dataclass(frozen=True)
class StyleBenchConfig:
    runs: tuple[tuple[str, Path], ...]  # (column name, stage-2 run directory)
    ae_runs: tuple[tuple[str, Path], ...] = ()  # (column name, stage-1 run directory)
    actions: tuple[str, ...] = WAVES
    data: Path = Path("data/bandai-hml")
    out: Path = Path("bench/styles")  # writes .json and .md
    samples: int = 8
    nfe: int = BENCH_NFE
    omega: float = BENCH_OMEGA
    diffusion_steps: int = 50


def style_prompt(action: str, style: str) -> str:
    """'a person waves both hands in an active way': the label's first phrasing and the style's
    first non-empty manner phrase ('normally' for the normal style)."""
    how = next(h for h in STYLES[style]["how"] if h)
    return f"{action_prompt(action)} {how}"


def run_style_bench(config: StyleBenchConfig) -> list[Path]:
    from tqdm import tqdm

    from mlct.data.corpus import load_split, load_stats
    from mlct.data.skeleton import FPS
    from mlct.inference.generate import Generator

    label_of = corpus_labels(config.data, "action")
    style_of = corpus_labels(config.data, "style")
    unknown = [a for a in config.actions if a not in ACTIONS]
    if unknown:
        raise ValueError(f"unknown action label(s) {unknown}; known: {', '.join(sorted(ACTIONS))}")
    records = [r for r in load_split(config.data, "train") if r.name in label_of]
    generators = {name: Generator(run) for name, run in config.runs}
    from mlct.models.reconstruction import reconstruct
    from mlct.models.runs import load_autoencoder

    autoencoders = {}  # name -> (model, feature mean, feature std), loaded once
    for name, run in config.ae_runs:
        model, ae_cfg = load_autoencoder(run)
        autoencoders[name] = (model, *load_stats(ae_cfg.data))
    result: dict = {"config": _config_dict(config), "actions": {}}
    for action in config.actions:
        frames = typical_frames(records, label_of, action)
        groups: dict[str, list] = {}
        for r in records:
            if label_of[r.name] == action:
                groups.setdefault(style_of.get(r.name, "none"), []).append(r)
        rows = {}
        for style, recs in tqdm(sorted(groups.items()), desc=f"styles of {action}", unit="style"):
            row: dict = {"clips": len(recs), "real": _mean_swings([r.features for r in recs]), "recon": {}}
            for name, (model, mean, std) in autoencoders.items():
                row["recon"][name] = _mean_swings(reconstruct(model, recs, mean, std))
            prompts = {"styled": style_prompt(action, style)} if style in STYLES else {}
            if style == "normal":
                prompts["plain"] = action_prompt(action)
            row["prompts"] = prompts
            row["generated"] = {}
            for name, gen in generators.items():
                steps = config.nfe if gen.method == "consistency" else config.diffusion_steps
                for kind, prompt in prompts.items():
                    feats = [gen.generate([prompt], [frames], steps, config.omega, seed, True).features[0]
                             for seed in range(config.samples)]
                    row["generated"][f"{name} {kind}"] = _mean_swings(feats)
            rows[style] = row
        result["actions"][action] = {"seconds": frames / FPS, "styles": rows}
    return write_bench_files(config.out, result, render_markdown(result))


def _mean_swings(features: list[np.ndarray]) -> float:
    return float(np.mean([feature_swings(f) for f in features]))


def _config_dict(config: StyleBenchConfig) -> dict:
    return {"runs": {n: str(p) for n, p in config.runs}, "ae_runs": {n: str(p) for n, p in config.ae_runs},
            "actions": list(config.actions), "samples": config.samples, "nfe": config.nfe,
            "omega": config.omega, "diffusion_steps": config.diffusion_steps}


def render_markdown(result: dict) -> str:
    cfg = result["config"]
    lines = [
        "# Wrist swings style by style (`mlct bench styles`)",
        "",
        "Mean swings per motion (peaks of 5 cm or more of a wrist relative to the pelvis). **real**: "
        "the training motions of the label and style; **recon**: an autoencoder's reconstructions of "
        f"them; the other columns: {cfg['samples']} samples (NFE {cfg['nfe']}, omega {cfg['omega']}, "
        "the label's median length) for \"a person <label> <style>\" (*styled*), and for the normal "
        "style also the style-less prompt (*plain*; Bandai's normal style is captioned without a "
        "style word). A style whose real motions barely swing (feminine: the hand waves, the wrist "
        "stays) cannot be judged by this count.",
        "",
    ]
    for action, block in result["actions"].items():
        styles = block["styles"]
        recon = list(next(iter(styles.values()))["recon"])
        gen = sorted({k for s in styles.values() for k in s["generated"]})
        table = []
        for style, s in styles.items():
            cells = [f"{s['recon'][n]:.1f}" for n in recon]
            cells += [f"{s['generated'][g]:.1f}" if g in s["generated"] else "-" for g in gen]
            table.append([style, str(s["clips"]), f"{s['real']:.1f}", *cells])
        header = ["style", "clips", "real", *(f"{n} recon" for n in recon), *gen]
        lines += [f"## {action} ({block['seconds']:.2f} s)", "", markdown_table(header, table, True), ""]
    return "\n".join(lines)


def config_with_runs(args: argparse.Namespace) -> StyleBenchConfig:
    """The bench's config from its arguments, --run and --ae-run read as NAME=DIR; torch set to --threads."""
    import torch

    from mlct.config import config_from_args, run_mapping

    torch.set_num_threads(args.threads)
    runs = tuple(run_mapping(item) for item in args.run)
    ae_runs = tuple(run_mapping(item) for item in args.ae_run)
    return config_from_args(StyleBenchConfig, args, runs=runs, ae_runs=ae_runs, actions=tuple(args.action))


def run_args(args: argparse.Namespace) -> list[Path]:
    return run_style_bench(config_with_runs(args))


def add_arguments(p: argparse.ArgumentParser) -> None:
    from mlct.config import add_config_arguments

    p.add_argument("--action", nargs="+", default=list(WAVES), help="action labels (default: the waves)")
    p.add_argument("--run", nargs="*", default=[], metavar="NAME=DIR", help="stage-2 runs to sample")
    p.add_argument("--ae-run", nargs="*", default=[], metavar="NAME=DIR", help="autoencoders to reconstruct")
    add_config_arguments(p, StyleBenchConfig, skip=("runs", "ae_runs", "actions"), helps={
        "out": "writes <out>.json and <out>.md", "samples": "samples per prompt (seeds 0..N-1)",
        "diffusion_steps": "DDIM steps for latent-diffusion runs"})
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads (1 leaves the other cores free)")
