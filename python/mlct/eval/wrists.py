"""`mlct bench wrists`: one label's wrist trajectories, real against reconstructed and generated.

The recognisers of `mlct bench actions` see a motion's length, and Bandai's lengths depend on the
label, so a held hand raise of a wave's length can pass as a wave. This figure shows what the
wrists do: one panel per source (real training motions, each autoencoder's reconstructions of
them, each stage-2 run's samples at the label's median length), the height of both wrists above
the pelvis against time. `style` restricts the real motions to one style and asks the runs for it
(the normal style with the style-less prompt); `axis` plots another coordinate than the height:
Bandai's normal-style waves swing sideways (x), which the height hardly shows.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from mlct.eval.settings import BENCH_NFE, BENCH_OMEGA


def wrist_heights(features: np.ndarray) -> np.ndarray:
    """(T, 2): the left and right wrist's height above the pelvis, metres."""
    from mlct.eval.actions import wrist_positions

    return wrist_positions(features)[..., 1]


def plot_wrists(
    action: str,
    runs: list[tuple[str, Path]],
    ae_runs: list[tuple[str, Path]],
    out: Path,
    data: Path = Path("data/bandai-hml"),
    motions: int = 3,
    nfe: int = BENCH_NFE,
    omega: float = BENCH_OMEGA,
    diffusion_steps: int = 50,
    style: str | None = None,
    axis: str = "y",
) -> Path:
    import matplotlib

    matplotlib.use("Agg")  # files only, no display
    import matplotlib.pyplot as plt

    from mlct.data.corpus import load_split, load_stats, read_labels
    from mlct.data.skeleton import FPS
    from mlct.eval.actions import action_labels, action_prompt, typical_frames, wrist_positions, wrist_swings
    from mlct.eval.styles import style_prompt
    from mlct.inference.generate import Generator

    if axis not in ("x", "y", "z"):
        raise ValueError(f"axis must be x, y or z, got {axis!r}")

    label_of = action_labels(data)
    train = [r for r in load_split(data, "train") if r.name in label_of]
    labels = sorted(set(label_of.values()))
    if action not in labels:
        raise ValueError(f"no training motion is labelled {action!r}; labels: {', '.join(labels)}")
    real = [r for r in train if label_of[r.name] == action]
    prompt = action_prompt(action)
    if style is not None:
        style_of = read_labels(data, "style") or {}
        real = [r for r in real if style_of.get(r.name) == style]
        if not real:
            styles = sorted({style_of.get(r.name) or "-" for r in train if label_of[r.name] == action})
            raise ValueError(f"no {action} motion has style {style!r}; its styles: {', '.join(styles)}")
        prompt = prompt if style == "normal" else style_prompt(action, style)
    real = real[:motions]
    panels: list[tuple[str, list[np.ndarray]]] = [("real training motions", [r.features for r in real])]
    if ae_runs:
        from mlct.models.reconstruction import reconstruct
        from mlct.models.runs import load_autoencoder

        mean, std = load_stats(data)
        for name, ae_dir in ae_runs:
            model, _ = load_autoencoder(ae_dir)
            panels.append((f"{name}: their reconstructions", reconstruct(model, real, mean, std)))
    frames = typical_frames(train, label_of, action)
    for name, run in runs:
        gen = Generator(run)
        steps, what = (nfe, "NFE") if gen.method == "consistency" else (diffusion_steps, "DDIM steps")
        res = gen.generate([prompt] * motions, [frames] * motions, steps, omega, seed=0)
        panels.append((f"{name}: '{prompt}', {what} {steps}, omega {omega}", res.features))
    fig, axes = plt.subplots(len(panels), 1, figsize=(9, 1.9 * len(panels)), sharex=True, squeeze=False)
    for ax, (title, feats) in zip(axes[:, 0], panels, strict=True):
        for k, f in enumerate(feats):
            h = wrist_positions(f)[..., "xyz".index(axis)]
            t = np.arange(len(h)) / FPS
            ax.plot(t, h[:, 0], color=f"C{k}", lw=1)
            ax.plot(t, h[:, 1], color=f"C{k}", lw=1, ls="--")
        swings = np.mean([wrist_swings(f) for f in feats])
        ax.set_title(f"{title} (mean swings {swings:.1f})", fontsize=8)
        ax.set_ylabel("m above pelvis" if axis == "y" else f"m, {axis} from pelvis", fontsize=7)
        ax.tick_params(labelsize=7)
    axes[-1, 0].set_xlabel("seconds (solid: left wrist, dashed: right; one colour per motion)", fontsize=7)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=80)
    plt.close(fig)
    return out


def run_args(args: argparse.Namespace) -> list[Path]:
    import torch

    from mlct.config import run_mapping

    torch.set_num_threads(args.threads)
    path = plot_wrists(
        args.action,
        [run_mapping(item) for item in args.run],
        [run_mapping(item) for item in args.ae_run],
        args.out,
        data=args.data,
        motions=args.motions,
        nfe=args.nfe,
        omega=args.omega,
        diffusion_steps=args.diffusion_steps,
        style=args.style,
        axis=args.axis,
    )
    return [Path(path)]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("action", help="an action label, e.g. wave-both-hands")
    p.add_argument("--run", nargs="*", default=[], metavar="NAME=DIR", help="stage-2 runs to sample")
    p.add_argument(
        "--ae-run", nargs="*", default=[], metavar="NAME=DIR", help="autoencoders to reconstruct with"
    )
    p.add_argument("--data", type=Path, default=Path("data/bandai-hml"))
    p.add_argument("--out", type=Path, default=Path("bench/wrists.png"))
    p.add_argument("--motions", type=int, default=3, help="real motions and samples per panel")
    p.add_argument("--nfe", type=int, default=BENCH_NFE)
    p.add_argument("--diffusion-steps", type=int, default=50, help="DDIM steps for latent-diffusion runs")
    p.add_argument("--omega", type=float, default=BENCH_OMEGA)
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads (1 leaves the other cores free)")
    p.add_argument(
        "--style", help="one style's real motions, and the runs asked for it (normal: no style word)"
    )
    p.add_argument("--axis", choices=["x", "y", "z"], default="y", help="wrist coordinate (y: height)")
