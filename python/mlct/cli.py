"""The one command line: `mlct <subcommand>`. Each subcommand imports its module lazily so that
`mlct --help` stays fast (torch takes seconds to import)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

DEFAULT_ARCHIVE = Path(__file__).resolve().parents[3] / "shared" / "data" / "bandai-namco-motion-bvh.tar.xz"
DEFAULT_DATA = Path("data/bandai-hml")


def _prepare_data(args: argparse.Namespace) -> int:
    from mlct.prepare import prepare

    report = prepare(
        Path(args.source),
        Path(args.out),
        Path(args.labels) if args.labels else None,
        seed=args.seed,
        mirror=not args.no_mirror,
        caption_count=args.captions,
        workers=args.workers,
        limit=args.limit,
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
    for s in report["skipped"]:
        print(f"  skipped {s['clip']}: {s['reason']}")
    print(f"wrote {args.out} (report: {Path(args.out) / 'report.json'})")
    return 0


def _render(args: argparse.Namespace) -> int:
    from mlct.render import render_file

    for out in render_file(
        Path(args.input), Path(args.out), fps=args.fps, strip=not args.no_strip, title=args.title
    ):
        print(f"wrote {out}")
    return 0


def _add_prepare(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("prepare-data", help="BVH clips -> HumanML3D-layout corpus")
    p.add_argument("--source", default=str(DEFAULT_ARCHIVE), help="a .tar.xz of BVH files or a folder")
    p.add_argument("--out", default=str(DEFAULT_DATA))
    p.add_argument("--labels", help="CSV with columns file,action,style[,caption] (default: Bandai names)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--captions", type=int, default=3, help="captions per clip")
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


# Subcommands from other modules register here: (module, function that adds its parsers).
EXTERNAL: list[tuple[str, str]] = [
    ("mlct.train_ae", "add_subcommands"),
    ("mlct.bench_ae", "add_subcommands"),
    ("mlct.train_ct", "add_subcommands"),
    ("mlct.generate", "add_subcommands"),
    ("mlct.gallery", "add_subcommands"),
    ("mlct.eval.cli", "add_subcommands"),
    ("export.export_onnx", "add_subcommands"),
    ("mlct.app_gradio", "add_subcommands"),
]
BUILTIN: list[Callable[[argparse._SubParsersAction], None]] = [_add_prepare, _add_render]


def build_parser() -> argparse.ArgumentParser:
    import importlib

    parser = argparse.ArgumentParser(
        prog="mlct", description="MLCT text-to-motion: data, training, export, apps"
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for add in BUILTIN:
        add(sub)
    for module, fn in EXTERNAL:
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as e:
            if e.name and (e.name == module or module.startswith(e.name + ".")):
                continue  # that part is not built in this checkout
            raise
        add = getattr(mod, fn, None)
        if add is not None:  # a module still being written may not register yet
            add(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (FileNotFoundError, ValueError) as e:
        print(f"mlct {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
