"""Step 4 of `mlct export`: a models folder as the browser and mlct.inference.onnx_pipeline read it:
the .onnx files, the tokenizer (rewritten for batch-1 use) and manifest.json (docs/CONTRACT.md)."""

from __future__ import annotations

import datetime as dt
import hashlib
import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import onnx

from mlct.data.skeleton import FPS, MAX_FRAMES, SMPL22, SMPL22_TPOSE
from mlct.inference.generate import Generator
from mlct.models import sampler as S
from mlct.models.text import MAX_TOKENS, model_dir

EXAMPLES = [
    "a person waves the right hand in a tired way",
    "a person walks forward",
    "an elderly person walks and turns left",
    "someone runs forward energetically",
    "a person raises both hands",
    "a person bows politely",
    "a happy person waves goodbye",
    "a woman waves the left hand gracefully",
]
ATTRIBUTION = (
    "Models trained on the Bandai Namco Research Motion dataset (Bandai Namco Research Inc., "
    "CC BY-NC 4.0): non-commercial use only, with attribution."
)
TOKENIZER_FILES = ("tokenizer.json", "tokenizer_config.json")


def sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def git_commit() -> str:
    try:
        return subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def io_spec(path: Path) -> tuple[list[dict], list[dict]]:
    m = onnx.load(str(path))

    def spec(v) -> dict:
        t = v.type.tensor_type
        dims = [d.dim_param or d.dim_value for d in t.shape.dim]
        return {
            "name": v.name,
            "dtype": onnx.helper.tensor_dtype_to_np_dtype(t.elem_type).name,
            "shape": dims,
        }

    init = {i.name for i in m.graph.initializer}
    return [spec(v) for v in m.graph.input if v.name not in init], [spec(v) for v in m.graph.output]


def bone_lengths_from_corpus(data: str) -> np.ndarray:
    from mlct.data.corpus import load_split

    recs = load_split(data, "train", with_joints=True)
    lengths = [
        SMPL22.bone_lengths(r.joints) for r in recs[:: max(1, len(recs) // 200)] if r.joints is not None
    ]
    return np.median(np.stack(lengths), axis=0)


def _motion(gen: Generator) -> dict:
    ae_data = json.loads((Path(gen.run.ae_run) / "config.json").read_text())["data"]
    rest = SMPL22.rest_pose(bone_lengths_from_corpus(ae_data), SMPL22_TPOSE)
    rest[:, 1] -= rest[:, 1].min()  # feet on the floor
    return {
        "fps": FPS,
        "min_frames": FPS,
        "max_frames": MAX_FRAMES,
        "joint_names": list(SMPL22.joint_names),
        "parents": list(SMPL22.parents),
        "rest_pose": [[round(float(v), 5) for v in p] for p in rest],
        "feature_dim": SMPL22.feature_dim,
    }


def _controls(gen: Generator) -> dict:
    """The run's sampling config and omega range; every reader of the controls reads them here."""
    tr, sampling = gen.run.train, gen.run.sampling
    return {
        "nfe": {"min": sampling.nfe_min, "max": sampling.nfe_max, "default": sampling.nfe},
        "omega": {
            "min": tr.omega_min if tr.omega_sampling else tr.omega,
            "max": tr.omega_max if tr.omega_sampling else tr.omega,
            "default": tr.omega,
            "step": 0.5,
        },
        "seconds": {"min": 1.0, "max": MAX_FRAMES / FPS, "default": sampling.seconds, "step": 0.1},
        "seed": {"min": 0, "max": 4294967295, "default": 0},
    }


def build_manifest(gen: Generator) -> dict:
    """Everything but the model files, in the manifest's key order; `with_models` completes it."""
    return {
        "format_version": 1,
        "name": f"mlct-{gen.run.name}",
        "created": "",
        "git_commit": git_commit(),
        "licence": {"code": "Apache-2.0", "models": "CC BY-NC 4.0", "attribution": ATTRIBUTION},
        "training_data": (
            "Bandai Namco Research Motion dataset 1 and 2 (3,070 BVH clips, 3.8 h), retargeted to "
            "the 22-joint HumanML3D skeleton; captions written from its action and style labels."
        ),
        "motion": _motion(gen),
        "latent": {
            "tokens": gen.run.model.latent_tokens,
            "dim": gen.run.model.latent_dim,
            "levels": gen.ae.cfg.levels,
        },
        "text": {
            "embedding_dim": 384,
            "max_tokens": MAX_TOKENS,
            "tokenizer": TOKENIZER_FILES[0],
            "tokenizer_config": TOKENIZER_FILES[1],
            "unconditional_prompt": "",
        },
        "sampler": S.Schedule().to_dict(),
        "controls": _controls(gen),
        "models": {},
        "examples": EXAMPLES,
    }


def with_models(manifest: dict, models: dict) -> dict:
    created = dt.datetime.now(dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    return manifest | {"created": created, "models": models}


def write_tokenizer(out: Path) -> None:
    """The text encoder's tokenizer, truncating at max_tokens and padding nothing (batch-1 inference)."""
    tok = json.loads((model_dir() / "tokenizer.json").read_text(encoding="utf-8"))
    tok["padding"] = None  # the package pads every prompt to 128 tokens
    tok["truncation"] = {
        "max_length": MAX_TOKENS,
        "strategy": "LongestFirst",
        "stride": 0,
        "direction": "Right",
    }
    (out / TOKENIZER_FILES[0]).write_text(json.dumps(tok, ensure_ascii=False), encoding="utf-8")
    shutil.copyfile(model_dir() / TOKENIZER_FILES[1], out / TOKENIZER_FILES[1])


def _model_entry(path: Path, precision: str) -> dict:
    inputs, outputs = io_spec(path)
    return {
        "file": path.name,
        "bytes": path.stat().st_size,
        "sha256": sha256(path),
        "precision": precision,
        "inputs": inputs,
        "outputs": outputs,
    }


def write_models_folder(out: Path, graphs: dict[str, Path], manifest: dict, link: bool = False) -> dict:
    """`out` holds exactly these graphs (precision read from their `<key>.<precision>.onnx` names), the
    tokenizer and the manifest naming them; link: hard links into a scratch folder instead of copies."""
    out.mkdir(parents=True, exist_ok=True)
    for stale in out.glob("*.onnx"):
        stale.unlink()
    models = {}
    for key, src in graphs.items():
        dst = out / src.name
        if link:
            os.link(src, dst)
        else:
            shutil.copyfile(src, dst)
        models[key] = _model_entry(dst, src.name.split(".")[1])
    from mlct_export.web_graph import add_web_graphs

    models = add_web_graphs(out, models)
    write_tokenizer(out)
    (out / "manifest.json").write_text(json.dumps(with_models(manifest, models), indent=2) + "\n")
    return models


def shipped_bytes(out: Path, models: dict) -> int:
    graphs = sum(m["bytes"] + m.get("web_graph", {}).get("bytes", 0) for m in models.values())
    return graphs + sum((out / f).stat().st_size for f in TOKENIZER_FILES)


# ---------------------------------------------------------------- precomputed text embeddings

TEXT_EMBEDDINGS_KEY = "text_embeddings"


def embedding_prompts(manifest: dict) -> list[str]:
    """The prompts a page can show before anyone types: the unconditional prompt and the examples
    (the first is the page's default), in that order, each once."""
    prompts = [str(manifest["text"]["unconditional_prompt"]), *manifest.get("examples", [])]
    return list(dict.fromkeys(p.strip() for p in prompts))


def encode_base64_f32(values: np.ndarray) -> str:
    """Little-endian float32 bytes as base64: exact, and a third of the JSON numbers' size."""
    import base64

    return base64.b64encode(np.asarray(values, dtype="<f4").tobytes()).decode("ascii")


def text_embeddings(models_dir: Path) -> dict:
    """The shipped text encoder's embedding of every prompt of `embedding_prompts`, so the browser's
    first motion needs neither the encoder's 24 MB download nor its build: manifest["text_embeddings"].
    Computed with onnxruntime on the shipped graph and tokenizer (mlct.inference.onnx_pipeline);
    tied to that graph by its sha256, so a page never uses a table written for another encoder."""
    from mlct.inference.onnx_pipeline import OnnxPipeline

    pipeline = OnnxPipeline(models_dir, threads=1)
    entries = []
    for prompt in embedding_prompts(pipeline.manifest):
        tokens = pipeline.tokenize(prompt)
        (embedding,) = pipeline._run(
            "text_encoder", input_ids=tokens.input_ids, attention_mask=tokens.attention_mask
        )
        entries.append(
            {
                "prompt": prompt,
                "tokens": int(tokens.input_ids.shape[1]),
                "embedding": encode_base64_f32(embedding.reshape(-1)),
            }
        )
    return {
        "text_encoder_sha256": pipeline.manifest["models"]["text_encoder"]["sha256"],
        "dtype": "float32",
        "byte_order": "little",
        "entries": entries,
    }


def refresh_text_embeddings(models_dir: Path) -> Path:
    """Rewrites models_dir/manifest.json with its text_embeddings recomputed from the files beside it,
    every other key and the key order kept (the table goes last when it is new). No retraining."""
    path = Path(models_dir) / "manifest.json"
    manifest = json.loads(path.read_text(encoding="utf-8"))
    manifest[TEXT_EMBEDDINGS_KEY] = text_embeddings(Path(models_dir))
    path.write_text(json.dumps(manifest, indent=2) + "\n", encoding="utf-8")
    return path

