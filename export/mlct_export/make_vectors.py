"""Test vectors for the TypeScript side (and the Python ONNX pipeline), from the shipped models.

`python -m mlct_export.make_vectors` (also run by `mlct export`) writes tests/vectors/{tokenizer,
noise,schedule,understanding,sampler_trace,motion_export,cleanup,rig_retarget,timeline}.json as
docs/CONTRACT.md lays out. understanding holds prompts' shipped-encoder embeddings with what the
manifest's label table makes of them (mlct.inference.understanding), which web/src/text/understanding.ts must
reproduce. The sampler trace records every denoiser input and output of the ONNX pipeline (on the
label table's anchor, as generate() runs), and the PyTorch pipeline's joints for the same noise
when a checkpoint is given. motion_export holds a generated
motion with the BVH channels and glTF node transforms that mlct.motion_io writes for it, which the
browser's exporters must match (tests/web/export/vectors.test.ts); cleanup and timeline hold the
clean-up's and the timeline join's output, which their TypeScript twins must reproduce; rig_retarget
the cleaned walk on every rig preset (mlct.motion_io.retarget), for a TypeScript twin to repeat.
"""

from __future__ import annotations

import argparse
import hashlib
import json
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import onnxruntime as ort
from tokenizers import Tokenizer

from mlct import SHIPPED_RUN_DIR
from mlct.inference import noise as N
from mlct.inference.onnx_pipeline import denoiser_step, is_blank
from mlct.inference.understanding import LabelTable, table_from_manifest, understand
from mlct.models import sampler as S

if TYPE_CHECKING:
    from mlct.inference.generate import Generator

SEED = 0
TOKENIZER_TEXTS = [
    "a person waves the right hand in a tired way",
    "",
    "A PERSON walks forward.",
    "someone runs, then stops!",
    "an elderly person walks and turns left",
    "naïve café-goer waves 👋",
    "x" * 40,
    " ".join(["walk"] * 200),  # over the limit: truncated
]
TRACE_CASES = [
    ("a person waves the right hand in a tired way", 1, 4.0, 0),
    ("a person waves the right hand in a tired way", 2, 4.0, 0),
    ("a person walks forward", 4, 2.0, 7),
    ("", 2, 4.0, 3),
    ("a boxer throws fast jabs", 2, 4.0, 1),  # a paraphrase: the denoiser gets its pair's anchor
]
# Prompts whose understanding the browser must reproduce, after the manifest's examples: every action
# family, styles, paraphrases the captions never use, and prompts far from all the model knows.
UNDERSTANDING_PROMPTS = [
    "a boxer throws fast jabs",
    "a person punches angrily",
    "a karate kick to the front",
    "someone slashes with a sword",
    "a person dashes ahead",
    "a person walks backwards",
    "walking to the right side",
    "a person steps to the left",
    "a person turns right while walking",
    "someone dances a short dance",
    "a person beckons someone to come over",
    "a guide shows the way with the hand",
    "a person says bye bye with both hands",
    "a person raises the left hand",
    "a person raises the right hand high",
    "someone answers yes with a nod",
    "a proud person walks",
    "a thug walks menacingly",
    "a childish person runs",
    "a feminine walk",
    "a sad person walks slowly",
    "a musical march",
    "A PERSON WALKS!",
    "jog",
    "the stock market fell today",
    "a bowl of soup on a table",
    "quantum chromodynamics lecture notes",
    "zzzz qqqq",
    # training captions themselves: at or above own_from the denoiser gets their own embedding
    "The person walks forward in a normal way.",
    "A proud person punches.",
    "A person waves the right hand.",
]


def _meta(generator: str, commit: str) -> dict:
    return {"seed": SEED, "commit": commit, "generator": generator}


def round_list(a: np.ndarray, digits: int = 7) -> list[float]:
    return [float(round(float(v), digits)) for v in np.asarray(a, dtype=np.float64).ravel()]


def write_vectors(models: Path, out: Path, torch_run: Path | None = None) -> list[Path]:
    return [p for p in _write_vectors(models, out, torch_run) if p is not None]


def _write_vectors(models: Path, out: Path, torch_run: Path | None) -> list[Path | None]:
    manifest = json.loads((models / "manifest.json").read_text())
    commit = manifest.get("git_commit", "unknown")
    out.mkdir(parents=True, exist_ok=True)
    tok = Tokenizer.from_file(str(models / manifest["text"]["tokenizer"]))
    sched = S.Schedule(**{k: v for k, v in manifest["sampler"].items() if k != "grid"})
    torch_gen = None
    if torch_run is not None and (torch_run / "last.pt").exists():
        from mlct.inference.generate import Generator

        torch_gen = Generator(torch_run)
    return [
        write_tokenizer_vector(tok, manifest["text"]["max_tokens"], out, commit),
        write_noise_vector(out, commit),
        write_schedule_vector(
            sched, (manifest["controls"]["nfe"]["min"], manifest["controls"]["nfe"]["max"]), out, commit
        ),
        write_understanding_vector(models, manifest, out, commit),
        write_sampler_trace(models, manifest, tok, sched, torch_gen, out),
        write_motion_export_vector(models, out, commit),
        write_cleanup_vector(models, out),
        write_rig_vector(out),
        write_timeline_vector(models, out),
    ]


def write_tokenizer_vector(tok: Tokenizer, max_tokens: int, out: Path, commit: str) -> Path:
    """Token ids with and without truncation."""
    rows = []
    for text in TOKENIZER_TEXTS:
        tok.no_truncation()
        full = tok.encode(text).ids
        tok.enable_truncation(max_tokens)
        enc = tok.encode(text)
        rows.append(
            {
                "text": text,
                "input_ids": enc.ids,
                "attention_mask": enc.attention_mask,
                "truncated": len(full) > max_tokens,
            }
        )
    return _dump(out / "tokenizer.json", {"meta": _meta("mlct_export.make_vectors", commit), "cases": rows})


def write_noise_vector(out: Path, commit: str) -> Path:
    cases = [
        {"seed": s, "count": c, "values": round_list(N.gaussians(s, c), 12)}
        for s, c in ((0, 8), (1, 7), (4294967295, 16), (123456789, 1024))
    ]
    return _dump(out / "noise.json", {"meta": _meta("mlct.inference.noise", commit), "cases": cases})


def write_schedule_vector(sched: S.Schedule, nfe_range: tuple[int, int], out: Path, commit: str) -> Path:
    """The grid, its scalings, and the step indices of every NFE the controls allow."""
    grid = np.array(sched.grid)
    return _dump(
        out / "schedule.json",
        {
            "meta": _meta("mlct.models.sampler", commit),
            "t": round_list(grid, 15),
            "alpha": round_list(S.alpha(sched, grid), 15),
            "sigma": round_list(S.sigma(sched, grid), 15),
            "c_skip": round_list(S.c_skip(sched, grid), 15),
            "c_out": round_list(S.c_out(sched, grid), 15),
            "indices": {
                str(k): S.step_indices(sched, k, nfe_range) for k in range(nfe_range[0], nfe_range[1] + 1)
            },
        },
    )


def exact_list(a: np.ndarray) -> list[float]:
    """float32 values as JSON numbers that read back to the same float32 (no rounding)."""
    return [float(v) for v in np.asarray(a, dtype=np.float32).ravel()]


def table_sha256(entry: dict) -> str:
    """What a vector names the label table by: its anchors' and prototypes' base64, in order, its
    thresholds, and its action and pair classifiers' weights and biases when it has them."""
    parts = [entry[k]["float16_base64"] for k in ("action_prototypes", "group_prototypes", "anchors")]
    parts += [repr(float(entry["style_margin"])), repr(float(entry["known_from"]))]
    if "own_from" in entry:
        parts.append(repr(float(entry["own_from"])))
    for key in ("action_classifier", "pair_classifier"):
        if key in entry:
            clf = entry[key]
            parts += [clf["weights"]["float16_base64"], *(repr(float(b)) for b in clf["bias"])]
    return hashlib.sha256("\n".join(parts).encode("ascii")).hexdigest()


def understanding_json(u) -> dict:  # noqa: ANN001 (mlct.inference.understanding.Understanding)
    return {
        "actions": [[a, s] for a, s in u.actions],
        "style": [u.style[0], u.style[1]],
        "group": u.group,
        "similarity": u.similarity,
        "known": u.known,
        "own": u.own,
    }


def write_understanding_vector(models: Path, manifest: dict, out: Path, commit: str) -> Path | None:
    """tests/vectors/understanding.json: prompts, their shipped-encoder embeddings (native CPU) and
    mlct.inference.understanding's answer for each, conditioning included. A manifest without a
    label table gets none (an older one is removed, so no test replays a table that is gone)."""
    from mlct.inference.onnx_pipeline import OnnxPipeline

    pipeline = OnnxPipeline(models, threads=1)
    if pipeline.labels is None:
        (out / "understanding.json").unlink(missing_ok=True)
        print(f"{models}/manifest.json has no label table (`mlct label-table`): no understanding.json")
        return None
    cases = []
    for prompt in [*manifest.get("examples", []), *UNDERSTANDING_PROMPTS]:
        embedding = pipeline.embed(prompt)
        u = pipeline.understand(embedding)
        cases.append(
            {"prompt": prompt, "embedding": exact_list(embedding)}
            | understanding_json(u)
            | {"conditioning": exact_list(u.conditioning)}
        )
    meta = _meta("mlct.inference.understanding", commit) | {
        "table_sha256": table_sha256(manifest["understanding"])
    }
    return _dump(out / "understanding.json", {"meta": meta, "cases": cases})


def _trace_case(
    sess: dict[str, ort.InferenceSession],
    ids: np.ndarray,
    sched: S.Schedule,
    case: tuple,
    manifest: dict,
    labels: LabelTable | None,
) -> dict:
    """One TRACE_CASES row through the shipped ONNX models: every denoiser input and output. With
    a label table the cluster model and the denoiser get the anchor of what it understood of the
    prompt (the empty prompt: its own embedding), as OnnxPipeline.generate(understood=True)."""
    prompt, nfe, omega, seed = case
    n, d = manifest["latent"]["tokens"], manifest["latent"]["dim"]
    emb = sess["text_encoder"].run(None, {"input_ids": ids, "attention_mask": np.ones_like(ids)})[0]
    seen = None if labels is None or is_blank(prompt) else understand(emb, labels)
    cond = emb if seen is None else seen.conditioning
    ref = sess["cluster"].run(None, {"embedding": cond})[0]
    noise = N.generation_noise(seed, nfe, (1, n, d))
    tr = S.sample(sched, denoiser_step(sess["denoiser"], cond, omega, ref), noise, nfe)
    frames = 2 * manifest["motion"]["fps"]
    joints = sess["decoder"].run(
        None, {"latent": tr.latent.astype(np.float32), "length": np.array([frames], np.int64)}
    )[0][0]
    return {
        "prompt": prompt,
        "nfe": nfe,
        "omega": omega,
        "seed": seed,
        "frames": frames,
        "embedding": round_list(emb),
        "understood": labels is not None,
        "understanding": None if seen is None else understanding_json(seen),
        "conditioning": exact_list(cond),
        "noise": round_list(noise, 10),
        "steps": [
            {
                "index": i,
                "t": float(t),
                "alpha": float(S.alpha(sched, t)),
                "sigma": float(S.sigma(sched, t)),
                "model_input": round_list(x),
                "model_output": round_list(y),
            }
            for i, t, x, y in zip(tr.indices, tr.times, tr.model_inputs, tr.model_outputs, strict=True)
        ],
        "latent": round_list(tr.latent),
        "joints": round_list(joints, 6),
    }


def write_sampler_trace(
    models: Path, manifest: dict, tok: Tokenizer, sched: S.Schedule, torch_gen: Generator | None, out: Path
) -> Path:
    """The sampler trace through the shipped ONNX models, with the PyTorch run's latent and joints
    for the same noise when a run is given."""
    sess = {
        k: ort.InferenceSession(str(models / v["file"]), providers=["CPUExecutionProvider"])
        for k, v in manifest["models"].items()
    }
    tok.enable_truncation(manifest["text"]["max_tokens"])
    entry = manifest.get("understanding")
    labels = None if entry is None else table_from_manifest(entry)
    traces = []
    for prompt, nfe, omega, seed in TRACE_CASES:
        ids = np.array([tok.encode(prompt).ids], np.int64)
        case = _trace_case(sess, ids, sched, (prompt, nfe, omega, seed), manifest, labels)
        if torch_gen is not None:
            g = torch_gen.generate([prompt], [case["frames"]], nfe, omega, seed)
            case["torch_latent"] = round_list(g.latents[0])
            case["torch_joints"] = round_list(g.joints[0], 6)
        traces.append(case)
    meta = _meta("mlct_export.make_vectors", manifest.get("git_commit", "unknown"))
    models_sha = {k: v["sha256"] for k, v in manifest["models"].items()}
    return _dump(out / "sampler_trace.json", {"meta": meta | {"models": models_sha}, "cases": traces})


EXPORT_CASE = ("a person walks forward", 2.0, 0)  # prompt, seconds, seed


def write_motion_export_vector(models: Path, out: Path, commit: str = "unknown") -> Path:
    """tests/vectors/motion_export.json: joints in, BVH channels and glTF node transforms out; and
    the same motion cleaned up with its rotation-only BVH text."""
    from mlct.inference.cleanup import cleanup
    from mlct.inference.onnx_pipeline import OnnxPipeline
    from mlct.motion_io.vectors import export_vector, rotation_only_vector

    pipeline = OnnxPipeline(models)
    prompt, seconds, seed = EXPORT_CASE
    nfe, omega = (pipeline.controls[k]["default"] for k in ("nfe", "omega"))
    result = pipeline.generate(  # raw, as written before the label table: it tests the writers
        prompt, nfe=int(nfe), omega=float(omega), seconds=seconds, seed=seed, understood=False
    )
    vector = export_vector(
        result.joints, pipeline.fps, pipeline.joint_names, pipeline.parents, pipeline.rest_pose
    )
    vector["rotation_only"] = rotation_only_vector(
        cleanup(result.joints), pipeline.fps, pipeline.joint_names, pipeline.parents, pipeline.rest_pose
    )
    meta = _meta("mlct.motion_io", commit) | {
        "prompt": prompt,
        "seconds": seconds,
        "nfe": nfe,
        "omega": omega,
    }
    return _dump(out / "motion_export.json", {"meta": meta | {"seed": seed}, **vector})


def write_cleanup_vector(models: Path, out: Path) -> Path:
    """tests/vectors/cleanup.json: generated motions and edge cases with the clean-up's output."""
    from mlct.inference import cleanup
    from mlct.inference.onnx_pipeline import OnnxPipeline

    pipeline = OnnxPipeline(models, threads=1)
    generated = {
        # the models' raw answer to the prompt: these vectors test the clean-up, not the label table
        name: pipeline.generate(prompt, 2, 4.0, cleanup.VECTOR_SECONDS, 0, understood=False).joints
        for name, prompt in cleanup.VECTOR_PROMPTS
    }
    payload = cleanup.vector_payload(cleanup.vector_cases(generated))
    payload["source"] = {
        "models": pipeline.manifest.get("name"),
        "prompts": dict(cleanup.VECTOR_PROMPTS),
        "seconds": cleanup.VECTOR_SECONDS,
        "nfe": 2,
        "omega": 4.0,
        "seed": 0,
        "writer": "python -m mlct_export.make_vectors",
    }
    return _dump(out / "cleanup.json", payload)


def write_rig_vector(out: Path) -> Path:
    """tests/vectors/rig_retarget.json: cleanup.json's cleaned walk retargeted onto every rig preset."""
    from mlct.motion_io.rig import preset_names
    from mlct.motion_io.vectors import rig_vector

    walk = next(c for c in json.loads((out / "cleanup.json").read_text())["cases"] if c["name"] == "walk")
    joints = np.array(walk["cleaned"], dtype=np.float64).reshape(walk["frames"], -1, 3)
    payload = rig_vector(joints, 20.0, preset_names())
    payload["source"] = {
        "motion": "cleanup.json: walk, cleaned",
        "writer": "python -m mlct_export.make_vectors",
    }
    return _dump(out / "rig_retarget.json", payload)


def write_timeline_vector(models: Path, out: Path) -> Path:
    """tests/vectors/timeline.json: generated segments in, the joined motion out."""
    from mlct.inference import timeline
    from mlct.inference.onnx_pipeline import OnnxPipeline

    pipeline = OnnxPipeline(models, threads=1)
    segments = timeline.VECTOR_SEGMENTS
    parts = [
        pipeline.generate(s.prompt, 2, 4.0, t, s.seed or 0, understood=False).joints  # as cleanup.json
        for s, t in zip(segments, timeline.generation_seconds(segments), strict=True)
    ]
    payload = timeline.vector_payload(parts, timeline.transition_frames())
    payload["source"] = {
        "models": pipeline.manifest.get("name"),
        "segments": [[s.prompt, s.seconds, s.seed] for s in segments],
        "nfe": 2,
        "omega": 4.0,
        "writer": "python -m mlct_export.make_vectors",
    }
    return _dump(out / "timeline.json", payload)


def _dump(path: Path, obj: dict) -> Path:
    path.write_text(json.dumps(obj, separators=(",", ":")) + "\n")
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--models", default="public/models")
    ap.add_argument("--out", default="tests/vectors")
    ap.add_argument("--run", default=SHIPPED_RUN_DIR, help="stage-2 run, PyTorch reference (optional)")
    a = ap.parse_args()
    for p in write_vectors(Path(a.models), Path(a.out), Path(a.run)):
        print(f"wrote {p}")


if __name__ == "__main__":
    main()
