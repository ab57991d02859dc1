"""The benchmarks' setting is the shipped model's default setting."""

import json

from mlct import SHIPPED_MODELS_DIR
from mlct.eval.settings import BENCH_NFE, BENCH_OMEGA, BENCH_SECONDS


def test_the_benchmarks_run_at_the_shipped_defaults():
    controls = json.loads((SHIPPED_MODELS_DIR / "manifest.json").read_text())["controls"]
    assert (controls["nfe"]["default"], controls["omega"]["default"], controls["seconds"]["default"]) == (
        BENCH_NFE, BENCH_OMEGA, BENCH_SECONDS)
