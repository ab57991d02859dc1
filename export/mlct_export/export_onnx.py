"""`mlct export --run runs/ct_cpu --out public/models/`: a stage-2 run as the browser's models folder,
in five steps, each its own module: trace (ONNX opset 17 of the text encoder, the cluster reference,
the denoiser step and the decoder), quantize (weight-only int8 candidates), parity (against PyTorch,
through OnnxPipeline, and the per-model precision rule), manifest (the shipped folder) and report
(latency, and the parity and size report under bench/).
"""

from __future__ import annotations

import argparse
import shlex
import shutil
import tempfile
from pathlib import Path

import torch

from mlct import SHIPPED_RUN_DIR
from mlct.data.skeleton import FPS
from mlct.inference.generate import Generator
from mlct_export.manifest import (
    build_manifest,
    refresh_text_embeddings,
    shipped_bytes,
    write_models_folder,
)
from mlct_export.parity import (
    PARITY_PROMPTS,
    choose_precision,
    fp32_errors,
    measure_variants,
    pipeline_error,
    torch_reference,
    variants,
)
from mlct_export.quantize import int8_candidates
from mlct_export.report import latency, sizes, write_report
from mlct_export.trace import trace_graphs


def load_run(run_dir: Path) -> Generator:
    torch.set_num_threads(1)
    gen = Generator(run_dir)
    if gen.dictionary is None:
        raise ValueError(
            "the browser pipeline needs clustering guidance; export a run with cluster_guidance on"
        )
    return gen


def export(
    run_dir: Path,
    out: Path,
    bench_dir: Path,
    nfe: int | None = None,
    omega: float | None = None,
    seconds: float | None = None,
) -> dict:
    """Parity is measured at nfe, omega and seconds, by default the controls' defaults."""
    gen = load_run(run_dir)
    manifest = build_manifest(gen)
    defaults = {k: c["default"] for k, c in manifest["controls"].items()}
    nfe = defaults["nfe"] if nfe is None else nfe
    omega = defaults["omega"] if omega is None else omega
    seconds = defaults["seconds"] if seconds is None else seconds
    work = Path(tempfile.mkdtemp(prefix="mlct-export-"))
    try:
        traced = trace_graphs(gen, work)
        fp32_err = fp32_errors(gen, traced)
        files8 = int8_candidates(traced.files, work)
        frames = int(round(seconds * FPS))
        reference = torch_reference(gen, nfe, omega, frames)
        controls = (nfe, omega, seconds)
        mixes = variants(traced.files, files8)
        parity = measure_variants(mixes, manifest, work / "variants", reference, controls)
        choice = choose_precision(parity)
        shipped = traced.files | {k: files8[k] for k, prec in choice.items() if prec == "int8"}
        models = write_models_folder(out, shipped, manifest)
        refresh_text_embeddings(out)
        parity["shipped"] = pipeline_error(out, reference, *controls)
        report = {
            "run": str(run_dir),
            "steps_trained": gen.steps_trained,
            "nfe": nfe,
            "omega": omega,
            "seconds": seconds,
            "prompts": len(PARITY_PROMPTS),
            "fp32_max_abs_error": fp32_err,
            "sizes_bytes": sizes(traced.files, files8),
            "pipeline": parity,
            "precision": choice,
            "ort_latency_ms": latency(gen, traced.files, files8, omega, frames),
            "shipped_total_bytes": shipped_bytes(out, models),
        }
    finally:
        shutil.rmtree(work, ignore_errors=True)
    write_report(report, bench_dir)
    return report


def _refresh(part: str, models: Path, bench: Path) -> int:
    """`mlct export --only PART`: one derived part of a models folder rewritten from its own files."""
    if part == "embeddings":
        print(f"wrote the text embeddings of {refresh_text_embeddings(models)}")
    elif part == "quality":
        from mlct_export.quality import refresh_quality

        try:
            entry = refresh_quality(models, Path(bench) / "pairs.json")
        except ValueError as e:
            raise SystemExit(f"mlct export --only quality: {e}") from None
        shares = ", ".join(f"NFE {p['nfe']} {p['share']:.3f}" for p in entry["nfe_sweep"]["points"])
        print(f"wrote the quality of {models / 'manifest.json'}: {shares}")
    else:
        from mlct_export.web_graph import refresh_web_graphs

        print(f"wrote the web graphs of {refresh_web_graphs(models)}")
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    if args.only:
        return _refresh(args.only, Path(args.out), Path(args.bench))
    from mlct.eval.report import bench_header, stamp_header

    header = bench_header(shlex.join(["mlct", *args.argv]))
    rep = export(Path(args.run), Path(args.out), Path(args.bench))
    stamp_header([Path(args.bench) / "export.json", Path(args.bench) / "export.md"], header)
    print(
        f"export: precision {rep['precision']}; shipped {rep['shipped_total_bytes'] / 1e6:.1f} MB; "
        f"pipeline joint error {rep['pipeline']['shipped']['joint_error_mm_mean']:.2f} mm; "
        f"report {Path(args.bench) / 'export.md'}"
    )
    from mlct_export.label_table import refresh_label_table
    from mlct_export.make_vectors import write_vectors

    # after parity: the label table changes what the ONNX pipeline feeds the denoiser, not the graphs
    evaluator = Path(args.evaluator) if (Path(args.evaluator) / "evaluator.pt").is_file() else None
    if evaluator is None:
        print(
            f"export: no {args.evaluator}/evaluator.pt: label table anchors not chosen by generating"
        )
    refresh_label_table(Path(args.out), Path(args.data), evaluator=evaluator)
    from mlct.inference.plan_lexicon import write_lexicon
    from mlct_export import plan_vectors

    # the planner's lexicon reads the label table's actions and styles: after it
    print(f"wrote {write_lexicon(Path(args.out), Path(args.data))}")
    for p in write_vectors(Path(args.out), Path(args.vectors), Path(args.run)):
        print(f"wrote {p}")
    print(f"wrote {plan_vectors.write(Path(args.out), Path(args.vectors) / 'plan.json')}")
    from mlct_export.quality import refresh_quality

    try:
        refresh_quality(Path(args.out), Path(args.bench) / "pairs.json")
    except ValueError as e:
        print(f"export: no quality per NFE and ω in the manifest yet ({e})")
    return 0


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("export", help="ONNX + int8 models, manifest and test vectors for the browser")
    p.add_argument("--run", default=SHIPPED_RUN_DIR, help="stage-2 run folder (the shipped one)")
    p.add_argument("--out", default="public/models", help="the models folder written")
    p.add_argument("--bench", default="bench")
    p.add_argument("--vectors", default="tests/vectors")
    p.add_argument("--data", default="data/bandai-hml", help="the corpus, for the label table")
    p.add_argument("--evaluator", default="runs/evaluator", help="chooses the label table's anchors")
    p.add_argument(
        "--only", choices=("embeddings", "web-graphs", "quality"),
        help="instead of exporting, rewrite one part of OUT from its shipped files: the manifest's "
        "precomputed text embeddings (from the shipped text encoder), the browser's prebuilt "
        "int8 graphs (<key>.web.onnx), or the quality per NFE and ω (from BENCH/pairs.json)",
    )  # fmt: skip
    p.set_defaults(func=_cmd_export)


def run_args(args: argparse.Namespace) -> list[Path]:
    """`mlct bench export`: the export measured into a scratch folder; only bench/export.* is kept."""
    with tempfile.TemporaryDirectory(prefix="mlct-bench-export-") as scratch:
        export(Path(args.run), Path(scratch), Path(args.out))
    return [Path(args.out) / "export.json", Path(args.out) / "export.md"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--run", default=SHIPPED_RUN_DIR, help="stage-2 run folder (the shipped one)")
    p.add_argument("--out", default="bench", help="writes OUT/export.json and OUT/export.md")
