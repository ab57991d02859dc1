"""The one command line: `mlct <subcommand>`. It sits at the top of the package, above every layer,
because its subcommands come from all of them (data, train, eval, export, apps). Each subcommand
module imports its heavy work (Gradio, onnxruntime sessions, corpora) only when the subcommand runs."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

from mlct.apps import generate_cli, gradio_app, plan_cli
from mlct.eval import benches
from mlct.eval import train as eval_train
from mlct.train import ae, ct, rebuild
from mlct_export import export_onnx, label_table, runs_from_models

DEFAULT_DATA = Path("data/bandai-hml")


def _prepare_data(args: argparse.Namespace) -> int:
    from mlct.data.prepare import prepare

    report = prepare(
        Path(args.source) if args.source else None,
        Path(args.out),
        Path(args.labels) if args.labels else None,
        seed=args.seed,
        mirror=not args.no_mirror,
        caption_count=args.captions,
        workers=args.workers,
        limit=args.limit,
        skeleton=args.skeleton,
        phrasings_file=Path(args.phrasings) if args.phrasings else None,
    )
    print(
        f"clips: {report['clips_converted']} converted, {report['clips_skipped']} skipped "
        f"(of {report['clips_found']}); windows: {report['windows']} "
        f"({report['windows_with_mirrors']} with mirrors); frames: {report['frames']}; "
        f"hours: {report['hours']}"
    )
    print("splits (clips):", report["split_clips"], " (windows):", report["split_windows"])
    print("per action:", report["per_action"])
    print("per style:", report["per_style"])
    print("skeletons:", report["skeletons"])
    for s in report["skipped"]:
        print(f"  skipped {s['file']}: {s['reason']}")
    if report["left_out"]:
        print(f"  left out {len(report['left_out'])} unlabelled BVH file(s); report.json lists them")
    print(f"wrote {args.out} (report: {Path(args.out) / 'report.json'})")
    return 0


def _render(args: argparse.Namespace) -> int:
    from mlct.apps.render import render_file

    for out in render_file(
        Path(args.input), Path(args.out), fps=args.fps, strip=not args.no_strip, title=args.title
    ):
        print(f"wrote {out}")
    return 0


def _add_prepare(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "prepare-data", help="BVH clips -> HumanML3D-layout corpus", description="See docs/OWN_DATA.md."
    )
    p.add_argument(
        "--source",
        help="a folder of BVH files (searched recursively), a .tar.xz/.tar.gz/.zip of them, or a clone of "
        "Bandai's repository (default: data/Bandai-Namco-Research-Motiondataset or "
        "data/bandai-namco-motion-bvh.tar.xz)",
    )
    p.add_argument(
        "--out",
        default=str(DEFAULT_DATA),
        help="the corpus folder; an existing one is replaced only if prepare-data made it",
    )
    p.add_argument("--labels", help="CSV with columns file,action,style[,caption] (default: Bandai names)")
    p.add_argument(
        "--skeleton",
        help="a mapping .json for every clip (see mlct skeleton-template; default: detect a shipped one)",
    )
    p.add_argument("--phrasings", help="a .json/.yaml of caption phrasings for new actions and styles")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--captions", type=int, default=3, help="captions per clip from phrasings (given ones: all kept)"
    )
    p.add_argument("--no-mirror", action="store_true", help="skip left/right mirror augmentation")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--limit", type=int, help="convert only the first N clips (for a quick look)")
    p.set_defaults(func=_prepare_data)


def _add_render(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "render", help="stick-figure GIF/MP4 (+ PNG strip) of a joints .npy, features .npy or BVH"
    )
    p.add_argument("input", help="new_joints .npy (T,22,3), new_joint_vecs .npy (T,263) or .bvh")
    p.add_argument("--out", required=True, help="output .gif or .mp4 (a .png strip is written beside it)")
    p.add_argument("--fps", type=float, default=20.0)
    p.add_argument("--title", default="")
    p.add_argument("--no-strip", action="store_true")
    p.set_defaults(func=_render)


def _skeleton_template(args: argparse.Namespace) -> int:
    from mlct.data.skeleton_template import run

    return run(Path(args.bvh), Path(args.out), force=args.force)


def _add_skeleton_template(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "skeleton-template",
        help="guess a skeleton mapping file (for prepare-data --skeleton) from a BVH's joints",
        description="Guesses Mixamo, Reallusion CC/iClone, CMU, Unreal mannequin and similar rigs; joints "
        "it cannot place are written as '?' for you to fill in. See docs/OWN_DATA.md.",
    )
    p.add_argument("bvh", help="a BVH file of the rig")
    p.add_argument("--out", required=True, help="the mapping file to write (.json)")
    p.add_argument("--force", action="store_true", help="overwrite --out if it exists")
    p.set_defaults(func=_skeleton_template)


# Every subcommand, in `mlct --help` order. Imported directly: a module that fails to import is an
# error at start-up, never a subcommand that quietly disappears from `mlct --help`.
SUBCOMMANDS: list[Callable[[argparse._SubParsersAction], None]] = [
    generate_cli.add_subcommands,
    plan_cli.add_subcommands,
    gradio_app.add_subcommands,
    _add_render,
    _add_prepare,
    _add_skeleton_template,
    ae.add_subcommands,
    ct.add_subcommands,
    eval_train.add_subcommands,
    export_onnx.add_subcommands,
    label_table.add_subcommands,
    runs_from_models.add_subcommands,
    rebuild.add_subcommands,
    benches.add_subcommands,
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="mlct", description="MLCT text-to-motion: data, training, export, apps"
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for add in SUBCOMMANDS:
        add(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(argv)
    args.argv = argv  # the command as typed, for the bench files' header
    try:
        return int(args.func(args) or 0)
    except ValueError as e:
        print(f"mlct {args.command}: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:  # missing files, permissions, a full disk: one line, no traceback
        where = f": {e.filename}" if e.filename and str(e.filename) not in str(e) else ""
        print(f"mlct {args.command}: error: {e}{where}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
