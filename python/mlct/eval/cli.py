"""Subcommands `mlct train-evaluator` and `mlct bench`, registered by mlct.cli.

Imports are inside the handlers: `mlct --help` must not pay for torch.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from mlct.config import config_from_args
from mlct.eval.settings import BENCH_NFE, BENCH_OMEGA, BENCH_SECONDS

DEFAULT_DATA = Path("data/bandai-hml")
DEFAULT_EVALUATOR = Path("runs/evaluator")


def _train_evaluator(args: argparse.Namespace) -> int:
    import torch

    from mlct.data.corpus import load_split, load_stats
    from mlct.eval.evaluator import load_evaluator
    from mlct.eval.evaluator_report import write_evaluator_report
    from mlct.eval.sentence import SentenceEmbedder
    from mlct.eval.train import TrainConfig, checkpoint_extra, train_evaluator

    torch.set_num_threads(args.threads)
    overrides = {k: getattr(args, k) for k in ("epochs", "patience", "seed") if getattr(args, k) is not None}
    config = TrainConfig(**overrides)
    mean, std = load_stats(args.data)
    sentences = SentenceEmbedder()
    train, val = load_split(args.data, "train"), load_split(args.data, "val")
    print(f"train {len(train)} motions, val {len(val)} motions")
    result = train_evaluator(train, val, mean, std, config, sentences)
    path = result.evaluator.save(args.out, extra=checkpoint_extra(result, config) | {"data": str(args.data)})
    print(
        f"best epoch {result.best_epoch}, val R-precision {result.best_val_r_precision}, "
        f"{result.seconds:.0f} s; wrote {path}"
    )
    if args.report:
        evaluator = load_evaluator(args.out, sentences)
        written = write_evaluator_report(
            evaluator, load_split(args.data, "test"), args.out, Path(args.report)
        )
        print(f"wrote {', '.join(str(p) for p in written)}")
    return 0


def _run_mapping(item: str) -> tuple[str, Path]:
    name, sep, path = item.partition("=")
    if not sep or not name or not path:
        raise ValueError(f"wants NAME=DIR (e.g. ct_cpu=runs/ct_cpu_v4_student), got {item!r}")
    return name, Path(path)


def _bench(args: argparse.Namespace) -> int:
    from mlct.eval.bench import BenchConfig, run_bench

    config = config_from_args(
        BenchConfig,
        args,
        mm_repeats=BenchConfig.mm_repeats if args.mm_repeats is None else args.mm_repeats,
        only=tuple(args.only or ()),
        run_dirs=tuple(_run_mapping(item) for item in args.run_dir or ()),
    )
    for path in run_bench(config):
        print(f"wrote {path}")
    return 0


def _seconds_or_typical(text: str) -> float | None:
    if text == "typical":
        return None
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds or 'typical', got {text!r}") from None


def _bench_actions(args: argparse.Namespace) -> int:
    import torch

    from mlct.eval.actions import ActionBenchConfig, run_action_bench

    torch.set_num_threads(args.threads)
    config = config_from_args(
        ActionBenchConfig,
        args,
        runs=tuple(_run_mapping(item) for item in args.run),
        ae_runs=tuple(_run_mapping(item) for item in args.ae_run),
    )
    for path in run_action_bench(config):
        print(f"wrote {path}")
    return 0


def _bench_styles(args: argparse.Namespace) -> int:
    import torch

    from mlct.eval.styles import StyleBenchConfig, run_style_bench

    torch.set_num_threads(args.threads)
    config = config_from_args(
        StyleBenchConfig,
        args,
        runs=tuple(_run_mapping(item) for item in args.run),
        ae_runs=tuple(_run_mapping(item) for item in args.ae_run),
        actions=tuple(args.action),
    )
    for path in run_style_bench(config):
        print(f"wrote {path}")
    return 0


def _plot_wrists(args: argparse.Namespace) -> int:
    import torch

    from mlct.eval.wrists import plot_wrists

    torch.set_num_threads(args.threads)
    path = plot_wrists(
        args.action,
        [_run_mapping(item) for item in args.run],
        [_run_mapping(item) for item in args.ae_run],
        args.out,
        data=args.data,
        motions=args.motions,
        nfe=args.nfe,
        omega=args.omega,
        diffusion_steps=args.diffusion_steps,
        style=args.style,
        axis=args.axis,
    )
    print(f"wrote {path}")
    return 0


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    from mlct.eval.styles import WAVES

    p = sub.add_parser(
        "train-evaluator", help="train the text-motion retrieval evaluator (train split; val stops)"
    )
    p.add_argument("--data", type=Path, default=DEFAULT_DATA)
    p.add_argument("--out", type=Path, default=DEFAULT_EVALUATOR)
    p.add_argument("--epochs", type=int, help="most epochs (default: TrainConfig's)")
    p.add_argument("--patience", type=int, help="epochs without val improvement before stopping")
    p.add_argument("--seed", type=int)
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads (1 leaves the other cores free)")
    p.add_argument("--report", default="bench/evaluator", help="write <report>.json/.md; '' to skip")
    p.set_defaults(func=_train_evaluator)

    p = sub.add_parser("bench", help="quality (FID, R-precision, ...) and AITS of every trained row")
    p.add_argument("--data", type=Path, default=DEFAULT_DATA)
    p.add_argument("--evaluator", type=Path, default=DEFAULT_EVALUATOR)
    p.add_argument("--runs", type=Path, default=Path("runs"), help="folder holding each row's run directory")
    p.add_argument("--models", type=Path, default=Path("public/models"), help="exported ONNX models")
    p.add_argument("--out", type=Path, default=Path("bench"))
    p.add_argument("--replications", type=int, default=20, help="Guo et al. and the paper use 20")
    p.add_argument(
        "--mm-repeats", type=int, help="generations per MultiModality text (default 30, as Guo et al.)"
    )
    p.add_argument(
        "--timing-repeats", type=int, default=20, help="timed generations per AITS (after warm-up)"
    )
    p.add_argument("--threads", type=int, default=1, help="CPU threads for PyTorch and onnxruntime")
    p.add_argument("--only", nargs="*", help="row keys to run (default: all)")
    p.add_argument(
        "--run-dir",
        nargs="*",
        metavar="NAME=DIR",
        help="where a run of rows.py lives when not at RUNS/NAME, e.g. ct_cpu=runs/ct_cpu_v4_student",
    )
    p.set_defaults(func=_bench)

    p = sub.add_parser(
        "bench-actions", help="per action label: is it performed? (kNN and text recognition of samples)"
    )
    p.add_argument(
        "--run", nargs="+", required=True, metavar="NAME=DIR", help="stage-2 runs, e.g. ct_cpu=runs/ct_cpu"
    )
    p.add_argument(
        "--ae-run", nargs="*", default=[], metavar="NAME=DIR",
        help="stage-1 runs whose reconstructions of the training motions get a row each",
    )
    p.add_argument("--data", type=Path, default=DEFAULT_DATA)
    p.add_argument("--evaluator", type=Path, default=DEFAULT_EVALUATOR)
    p.add_argument("--out", type=Path, default=Path("bench/actions"), help="writes <out>.json and <out>.md")
    p.add_argument("--samples", type=int, default=10, help="generated motions per label (seeds 0..N-1)")
    p.add_argument("--nfe", type=int, default=BENCH_NFE)
    p.add_argument("--omega", type=float, default=BENCH_OMEGA)
    p.add_argument(
        "--seconds", type=_seconds_or_typical, default=BENCH_SECONDS,
        help="length of every generated motion, or 'typical': each label at its training median",
    )
    p.add_argument("--diffusion-steps", type=int, default=50, help="DDIM steps for latent-diffusion runs")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads (1 leaves the other cores free)")
    p.add_argument(
        "--add", action="store_true",
        help="keep the rows of <out>.json for the runs not named here (its settings must match)",
    )
    p.set_defaults(func=_bench_actions)

    p = sub.add_parser(
        "bench-styles", help="one label's wrist swings style by style: real, reconstructed, generated"
    )
    p.add_argument(
        "--action", nargs="+", default=list(WAVES), help="action labels (default: the three waves)"
    )
    p.add_argument("--run", nargs="*", default=[], metavar="NAME=DIR", help="stage-2 runs to sample")
    p.add_argument(
        "--ae-run", nargs="*", default=[], metavar="NAME=DIR", help="autoencoders to reconstruct with"
    )
    p.add_argument("--data", type=Path, default=DEFAULT_DATA)
    p.add_argument("--out", type=Path, default=Path("bench/styles"), help="writes <out>.json and <out>.md")
    p.add_argument("--samples", type=int, default=8, help="samples per prompt (seeds 0..N-1)")
    p.add_argument("--nfe", type=int, default=BENCH_NFE)
    p.add_argument("--omega", type=float, default=BENCH_OMEGA)
    p.add_argument("--diffusion-steps", type=int, default=50, help="DDIM steps for latent-diffusion runs")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads (1 leaves the other cores free)")
    p.set_defaults(func=_bench_styles)

    p = sub.add_parser(
        "plot-wrists", help="one label's wrist heights over time: real, reconstructed, generated"
    )
    p.add_argument("action", help="an action label, e.g. wave-both-hands")
    p.add_argument("--run", nargs="*", default=[], metavar="NAME=DIR", help="stage-2 runs to sample")
    p.add_argument(
        "--ae-run", nargs="*", default=[], metavar="NAME=DIR", help="autoencoders to reconstruct with"
    )
    p.add_argument("--data", type=Path, default=DEFAULT_DATA)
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
    p.set_defaults(func=_plot_wrists)
