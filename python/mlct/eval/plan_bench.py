"""`mlct bench plan`: how honest and how right the planner is, on the frozen sets (tests/prompts):

- out of vocabulary (oov.jsonl): the share of prompts with a segment flagged unknown (target >= 0.90);
- false alarms (heldout.jsonl, the 292 single-action prompts): the share flagged (target <= 0.03);
- composition (compositional.jsonl): the share planned as the expected segments in order, each
  with its action and layer, an unknown segment as unknown (target >= 0.85);
- speed: the mean time to plan one prompt (Python; the browser's is measured by tests/web bench).

`--dev` measures the two plan-dev sets and selection.jsonl instead: the sets the vocabulary is tuned on.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

from mlct.eval.prompt_sets import load_prompt_set, prompt_set_path, prompt_set_sha256
from mlct.eval.report import markdown_table, write_bench_files

TARGETS = {
    "oov_flagged": (">=", 0.90),
    "heldout_flagged": ("<=", 0.03),
    "compositional_planned": (">=", 0.85),
}
FROZEN = {"oov": "oov", "heldout": "heldout", "compositional": "compositional"}
DEV = {"oov": "plan-dev-oov", "heldout": "selection", "compositional": "plan-dev-compositional"}


def read_jsonl(name: str) -> list[dict]:
    """The rows of a plan set (oov: id, prompt, unknown; compositional: id, prompt, plan)."""
    path = prompt_set_path(name)
    return [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines() if line.strip()]


def flagged(plan: dict) -> bool:
    return any(not s["known"] for s in plan["segments"])


def planned_as(plan: dict) -> list[str]:
    """The plan in the sets' notation: 'action', 'action@layer' for a layer, '?' for unknown."""
    out = []
    for s in plan["segments"]:
        if not s["known"]:
            out.append("?")
        else:
            out.append(s["action"] if s["layer"] == "whole" else f"{s['action']}@{s['layer']}")
    return out


def measure(lexicon, sets: dict[str, str]) -> dict:
    from mlct.inference.plan import plan

    oov = read_jsonl(sets["oov"])
    heldout = [{"id": c.id, "prompt": c.prompt} for c in load_prompt_set(sets["heldout"])]
    comp = read_jsonl(sets["compositional"])
    start = time.perf_counter()
    plans = {r["id"]: plan(r["prompt"], lexicon) for r in [*oov, *heldout, *comp]}
    ms = (time.perf_counter() - start) * 1000 / len(plans)
    missed = [
        (r["prompt"], plans[r["id"]]["segments"][0]["action"]) for r in oov if not flagged(plans[r["id"]])
    ]
    alarms = [(r["prompt"], plans[r["id"]]["unknown"]) for r in heldout if flagged(plans[r["id"]])]
    wrong = [
        (r["prompt"], r["plan"], planned_as(plans[r["id"]]))
        for r in comp
        if planned_as(plans[r["id"]]) != r["plan"]
    ]
    return {
        "sets": {k: {"name": v, "sha256": prompt_set_sha256(v), "prompts": n}
                 for (k, v), n in zip(sets.items(), (len(oov), len(heldout), len(comp)), strict=True)},
        "oov_flagged": round(1 - len(missed) / len(oov), 4),
        "heldout_flagged": round(len(alarms) / len(heldout), 4),
        "compositional_planned": round(1 - len(wrong) / len(comp), 4),
        "ms_per_prompt_python": round(ms, 3),
        "prompts": [r["prompt"] for r in [*oov, *heldout, *comp]],
        "oov_missed": [{"prompt": p, "planned": a} for p, a in missed],
        "heldout_alarms": [{"prompt": p, "unknown": u} for p, u in alarms],
        "compositional_wrong": [{"prompt": p, "expected": e, "planned": g} for p, e, g in wrong],
    }  # fmt: skip


def typescript_speed(lexicon_path: Path, prompts: list[str]) -> dict | None:
    """web/src/text/plan.ts timed by scripts/bench-plan.mjs in Node (V8); None without Node."""
    node = shutil.which("node")
    if node is None:
        return None
    script = Path(__file__).resolve().parents[3] / "scripts" / "bench-plan.mjs"
    with tempfile.TemporaryDirectory() as tmp:
        listed = Path(tmp) / "prompts.json"
        listed.write_text(json.dumps(prompts), encoding="utf-8")
        done = subprocess.run(
            [node, str(script), str(lexicon_path), str(listed)], capture_output=True, text=True
        )
    if done.returncode != 0:
        raise RuntimeError(f"scripts/bench-plan.mjs failed: {done.stderr.strip().splitlines()[-1:]}")
    return json.loads(done.stdout)


def _meets(value: float, target: tuple[str, float]) -> bool:
    return value >= target[1] if target[0] == ">=" else value <= target[1]


def _ts_text(result: dict) -> str:
    ts = result.get("typescript")
    if not ts:
        return "TypeScript: not measured (no Node)."
    return (
        f"TypeScript (Node {ts['node']}, V8): {ts['ms_mean']:.3f} ms a prompt on average, "
        f"p95 {ts['ms_p95']:.3f} ms, "
        f"slowest {ts['ms_max']:.3f} ms; the lexicon decoded once in {ts['lexicon_ms']:.1f} ms."
    )


def markdown(result: dict, dev: bool) -> str:
    rows = [
        [name, f"{result[name]:.3f}", f"{op} {goal:.2f}", "yes" if _meets(result[name], (op, goal)) else "no"]
        for name, (op, goal) in TARGETS.items()
    ]
    sets = ", ".join(f"{v['name']} ({v['prompts']})" for v in result["sets"].values())
    lines = [
        "# Planner: unknown actions and composition" + (" (dev sets)" if dev else ""),
        "",
        f"Sets: {sets}. Python: {result['ms_per_prompt_python']:.3f} ms a prompt. {_ts_text(result)}",
        "",
        markdown_table(["measure", "value", "target", "met"], rows),
        "",
        "## Out-of-vocabulary prompts not flagged",
        "",
        *[f"- {m['prompt']} (planned as {m['planned']})" for m in result["oov_missed"]],
        "",
        "## Single-action prompts flagged",
        "",
        *[f"- {m['prompt']} (unknown: {', '.join(m['unknown']) or 'no action word'})"
          for m in result["heldout_alarms"]],
        "",
        "## Compositional prompts planned otherwise",
        "",
        *[f"- {m['prompt']}: expected {' / '.join(m['expected'])}, planned {' / '.join(m['planned'])}"
          for m in result["compositional_wrong"]],
        "",
    ]  # fmt: skip
    return "\n".join(lines)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--models", default="public/models", help="the models folder whose plan lexicon is measured"
    )
    p.add_argument("--dev", action="store_true", help="the tuning sets instead (writes bench/plan_dev.*)")
    p.add_argument("--out", default="bench/plan", help="output stem (.json and .md)")


def run_args(args: argparse.Namespace) -> list[Path]:
    from mlct.inference.plan import lexicon_of
    from mlct.inference.plan_lexicon import read_lexicon

    models = Path(args.models)
    lexicon = lexicon_of(read_lexicon(models))
    result = measure(lexicon, DEV if args.dev else FROZEN)
    manifest = json.loads((models / "manifest.json").read_text(encoding="utf-8"))
    result["typescript"] = typescript_speed(models / manifest["plan"]["file"], result.pop("prompts"))
    result["lexicon_sha256"] = manifest["plan"]["sha256"]
    out = Path(args.out + "_dev" if args.dev and args.out == "bench/plan" else args.out)
    return write_bench_files(out, {"dev": args.dev, "targets": TARGETS, **result}, markdown(result, args.dev))
