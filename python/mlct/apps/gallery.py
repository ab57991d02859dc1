"""`mlct bench gallery`: one row of key poses per action label, generated from a caption that names
the action (the first phrasing in mlct.data.captions), for eyeballing a trained model."""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from mlct import SHIPPED_RUN_DIR  # noqa: E402
from mlct.apps.render import _bounds, _draw  # noqa: E402
from mlct.data.captions import ACTIONS  # noqa: E402
from mlct.eval.settings import BENCH_NFE, BENCH_OMEGA, BENCH_SECONDS  # noqa: E402


def gallery(run: Path, out: Path, nfe: int = BENCH_NFE, omega: float = BENCH_OMEGA,
            seconds: float = BENCH_SECONDS, seed: int = 0,
            poses: int = 5, actions: list[str] | None = None) -> Path:
    from mlct.inference.generate import Generator, seconds_to_frames

    gen = Generator(run)
    names = actions or [a for a in ACTIONS if a != "dance-long"]
    prompts = [f"a person {ACTIONS[a][0]}" for a in names]
    frames = seconds_to_frames(seconds)
    res = gen.generate(prompts, [frames] * len(prompts), nfe, omega, seed)
    cols = 6
    rows = -(-len(prompts) // cols)
    fig = plt.figure(figsize=(2.3 * cols, 2.5 * rows), dpi=80)
    for r, (prompt, joints) in enumerate(zip(prompts, res.joints, strict=True)):
        ax = fig.add_subplot(rows, cols, r + 1, projection="3d")
        bounds = _bounds(joints, min_half=0.9)
        # a strobe, as in the paper's figures: poses along the motion, darker with time
        for k, f in enumerate(np.linspace(0, len(joints) - 1, poses).round().astype(int)):
            _draw(ax, joints, int(f), bounds, alpha=0.25 + 0.75 * k / (poses - 1), trail=k == poses - 1)
        ax.set_title(prompt.replace("a person ", ""), fontsize=8)
    fig.suptitle(f"{run.name}: NFE {nfe}, omega {omega}, {seconds} s, seed {seed} "
                 f"(prompt: 'a person ...')", fontsize=9, y=0.995)
    # leave the title its own band: at top=0.95 it overprinted the first row's captions
    fig.subplots_adjust(left=0.0, right=1.0, top=0.93, bottom=0.0, wspace=0.0, hspace=0.1)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out


def run_args(args: argparse.Namespace) -> list[Path]:
    return [gallery(Path(args.run), Path(args.out), args.nfe, args.omega, args.seconds, args.seed)]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--run", default=SHIPPED_RUN_DIR)
    p.add_argument("--out", default="docs/samples.png")
    p.add_argument("--nfe", type=int, default=BENCH_NFE)
    p.add_argument("--omega", type=float, default=BENCH_OMEGA)
    p.add_argument("--seconds", type=float, default=BENCH_SECONDS)
    p.add_argument("--seed", type=int, default=0)
