"""`mlct bench NAME [options]`: every benchmark behind a shipped number, by name; `mlct bench --list`.

A benchmark is an entry of BENCHES: its name, one line of help and the module that measures it. The
module has two functions, `add_arguments(parser)` (its options, with their defaults) and
`run_args(args) -> list[Path]` (measures, writes its files, returns their paths). The front stamps
every .json and .md it wrote with the shared header (mlct.eval.report.bench_header: the command,
commit, date, machine and load of the measurement), so a bench file always names the command that
rewrites it. An entry without a module is measured by another tool; --list names its command.

Adding a benchmark is one line here and those two functions in its module.
"""

from __future__ import annotations

import argparse
import importlib
import shlex
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType


@dataclass(frozen=True)
class Bench:
    name: str
    help: str
    module: str | None  # has add_arguments(parser) and run_args(args) -> written paths
    command: str = ""  # the command that rewrites its files when `module` is None

    def load(self) -> ModuleType:
        if self.module is None:
            raise ValueError(f"bench {self.name} is not run by mlct: run `{self.command}`")
        return importlib.import_module(self.module)


BENCHES: tuple[Bench, ...] = (
    Bench("quality", "FID, R-precision, MM-Dist, diversity and AITS of every row -> bench/quality.*",
          "mlct.eval.bench"),
    Bench("hard", "R-precision on confusable pools beside Guo et al.'s -> bench/quality_hard.*",
          "mlct.eval.hard_bench"),
    Bench("ae", "autoencoder reconstruction on the test split -> bench/ae.*",
          "mlct.eval.ae_bench"),
    Bench("recogniser", "fit the motion recogniser on real clips; accuracy per label -> bench/recogniser.*",
          "mlct.eval.recogniser_bench"),
    Bench("pairs", "every (action, style) pair performed? per NFE and per ω, recognised -> bench/pairs.*",
          "mlct.eval.pairs_bench"),
    Bench("styles", "wrist swings style by style: real, reconstructed, generated -> bench/styles.*",
          "mlct.eval.styles"),
    Bench("prompts", "share of a frozen prompt set performed as the asked label -> bench/prompts.*",
          "mlct.eval.prompts_bench"),
    Bench("plan", "prompts as plans: unknown actions flagged, false alarms, sequences and layers "
          "-> bench/plan.*", "mlct.eval.plan_bench"),
    Bench("style-kept", "is a prompt's asked style kept? -> bench/style_kept.*", "mlct.eval.style_kept"),
    Bench("physics", "skating, penetration, jerk, bone lengths with and without the clean-up "
          "-> bench/physics.*", "mlct.eval.physics_bench"),
    Bench("timeline", "jerk, skating and root jumps at a timeline's joins -> bench/timeline.*",
          "mlct.apps.timeline_bench"),
    Bench("evaluator", "how well the trained evaluator retrieves real test pairs -> bench/evaluator.*",
          "mlct.eval.evaluator_report"),
    Bench("export", "parity, sizes and latency of an export (into a scratch folder) -> bench/export.*",
          "mlct_export.export_onnx"),
    Bench("bvh", "BVH joint error in four readers (mlct, bvhio, three.js, Blender), both BVH forms "
          "-> bench/bvh.*", "mlct.motion_io.bvh_bench"),
    Bench("rig", "retargeting error per rig preset and joint, rotations only -> bench/rig.*",
          "mlct.motion_io.rig_bench"),
    Bench("gallery", "key poses generated for every action label -> docs/samples.png", "mlct.apps.gallery"),
    Bench("web", "the page in headless Chromium: latency, cold start -> bench/web.*", None,
          "npm run bench:web"),
)
BY_NAME = {b.name: b for b in BENCHES}


def listing() -> str:
    """One line a benchmark, for `mlct bench --list`."""
    width = max(len(b.name) for b in BENCHES)
    return "\n".join(
        f"{b.name:<{width}}  {b.help}" + (f" ({b.command})" if b.module is None else "") for b in BENCHES
    )


def _bench(args: argparse.Namespace) -> int:
    from mlct.eval.report import bench_header, stamp_header

    if args.list:
        print(listing())
        return 0
    if args.bench is None:
        raise ValueError(f"name a benchmark: {', '.join(BY_NAME)} (one line each: mlct bench --list)")
    bench = BY_NAME[args.bench]
    header = bench_header("mlct " + shlex.join(args.argv))  # taken before: the load while measuring
    written = [Path(p) for p in bench.load().run_args(args)]
    stamp_header(written, header)
    for path in written:
        print(f"wrote {path}")
    return 0


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "bench", help="run a benchmark by name (mlct bench --list); writes bench/NAME.{json,md}",
        description="Every benchmark behind a shipped number. `mlct bench NAME --help` gives its options.",
    )
    p.add_argument("--list", action="store_true", help="one line per benchmark")
    names = p.add_subparsers(dest="bench", metavar="NAME")
    for bench in BENCHES:
        q = names.add_parser(bench.name, help=bench.help, description=bench.help)
        if bench.module is not None:
            bench.load().add_arguments(q)
    p.set_defaults(func=_bench)
