"""Times the exported ONNX pipeline in Python (onnxruntime, CPU) for bench/web.*.

Called by scripts/bench-web.mjs with the project venv, in the same run as the browser
measurements, so both sides see the same machine load. Uses mlct.inference.onnx_pipeline, the
Python twin of the web worker (same stages, same sampler, same noise). Prints JSON.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
from pathlib import Path

import onnxruntime as ort


def median_timings(runs: list) -> dict:
    steps = len(runs[0].denoiser_ms)
    return {
        "encode_ms": statistics.median(r.text_ms for r in runs),
        "cluster_ms": statistics.median(r.cluster_ms for r in runs),
        "steps_ms": [statistics.median(r.denoiser_ms[k] for r in runs) for k in range(steps)],
        "decode_ms": statistics.median(r.decode_ms for r in runs),
        "total_ms": statistics.median(r.total_ms for r in runs),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", type=Path, required=True, help="folder with manifest.json")
    parser.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--nfe", type=int, nargs="+", default=[1, 2, 4, 8])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--prompt", default="a person walks forward")
    parser.add_argument("--seconds", type=float, default=4.0)
    args = parser.parse_args()
    try:
        from mlct.inference.onnx_pipeline import OnnxPipeline
    except ImportError as error:
        print(f"mlct.inference.onnx_pipeline is not importable ({error}): .venv/bin/pip install -e .[dev]", file=sys.stderr)
        return 1

    results = []
    for threads in args.threads:
        t0 = time.perf_counter()
        pipeline = OnnxPipeline(args.models, threads=threads)
        load_ms = (time.perf_counter() - t0) * 1e3
        pipeline.generate(args.prompt, args.nfe[0], 4.0, args.seconds, 0)  # first run allocates; not timed
        for nfe in args.nfe:
            runs = [pipeline.generate(args.prompt, nfe, 4.0, args.seconds, seed).timings for seed in range(args.repeats)]
            results.append({"threads": threads, "nfe": nfe, "load_ms": load_ms, "median": median_timings(runs)})
    print(json.dumps({
        "onnxruntime": ort.__version__,
        "python": platform.python_version(),
        "prompt": args.prompt,
        "seconds": args.seconds,
        "repeats": args.repeats,
        "results": results,
    }))
    return 0


if __name__ == "__main__":
    sys.exit(main())
