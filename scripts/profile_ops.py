"""Per-operator time of the shipped models in onnxruntime Python (CPU, one thread), from
onnxruntime's own profiler: the native side of bench/web.md's per-op table (the WASM side is
scripts/profile-ops.mjs, same inputs). Prints JSON.

    .venv/bin/python scripts/profile_ops.py [--runs 20] [--warm-up 60]
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import onnxruntime as ort
from tokenizers import Tokenizer

REPO = Path(__file__).resolve().parents[1]


def feeds_for(key: str, manifest: dict, models: Path, frames: int) -> dict:
    n, d = manifest["latent"]["tokens"], manifest["latent"]["dim"]
    e = manifest["text"]["embedding_dim"]

    def noise(size: int) -> np.ndarray:  # the same values as profile-ops.mjs
        return (np.sin(np.arange(size, dtype=np.float64) * 12.9898) * 0.5).astype(np.float32)

    if key == "text_encoder":
        tok = Tokenizer.from_file(str(models / manifest["text"]["tokenizer"]))
        tok.no_padding()
        ids = np.asarray([tok.encode(manifest["examples"][0]).ids], dtype=np.int64)
        return {"input_ids": ids, "attention_mask": np.ones_like(ids)}
    if key == "cluster":
        return {"embedding": noise(e).reshape(1, e)}
    if key == "denoiser":
        return {
            "sample": noise(n * d).reshape(1, n, d),
            "timestep": np.asarray([0.5], np.float32),
            "embedding": noise(e).reshape(1, e),
            "omega": np.asarray([4.0], np.float32),
            "reference": noise(n * d).reshape(1, n, d),
        }
    return {"latent": noise(n * d).reshape(1, n, d), "length": np.asarray([frames], np.int64)}


def profile(path: Path, feeds: dict, runs: int, warm_up: int) -> dict:
    def session(profiling: bool, prefix: str) -> ort.InferenceSession:
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = 1
        opts.inter_op_num_threads = 1
        opts.log_severity_level = 3
        opts.enable_profiling = profiling
        opts.profile_file_prefix = prefix
        opts.add_free_dimension_override_by_name("batch", 1)  # as the browser pins it (worker.ts)
        return ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])

    plain = session(False, "")
    for _ in range(warm_up):
        plain.run(None, feeds)
    wall = []
    for _ in range(runs):
        t0 = time.perf_counter()
        plain.run(None, feeds)
        wall.append((time.perf_counter() - t0) * 1e3)
    with tempfile.TemporaryDirectory() as work:
        s = session(True, str(Path(work) / "prof"))
        for _ in range(warm_up + runs):
            s.run(None, feeds)
        events = json.loads(Path(s.end_profiling()).read_text())
    run_events = [e for e in events if e.get("name") == "model_run"][-runs:]
    start = run_events[0]["ts"]
    ops: dict[str, dict] = {}
    for e in events:
        if e.get("cat") != "Node" or not e["name"].endswith("_kernel_time") or e["ts"] < start:
            continue
        entry = ops.setdefault(e["args"].get("op_name", "unknown"), {"ms": 0.0, "calls": 0.0})
        entry["ms"] += e["dur"] / 1e3 / len(run_events)
        entry["calls"] += 1 / len(run_events)
    return {
        "medianMs": statistics.median(wall),
        "runMs": sum(e["dur"] for e in run_events) / 1e3 / len(run_events),
        "ops": ops,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", type=Path, default=REPO / "public/models")
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--warm-up", type=int, default=60)
    parser.add_argument("--frames", type=int, default=80)
    args = parser.parse_args()
    manifest = json.loads((args.models / "manifest.json").read_text())
    out = {"runtime": f"onnxruntime {ort.__version__} (CPU, 1 thread)", "models": {}}
    for key in ("text_encoder", "cluster", "denoiser", "decoder"):
        path = args.models / manifest["models"][key]["file"]
        feeds = feeds_for(key, manifest, args.models, args.frames)
        out["models"][key] = profile(path, feeds, args.runs, args.warm_up)
    print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
