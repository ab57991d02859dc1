"""The manifest's precomputed text embeddings (export/mlct_export/manifest.py) are the shipped text
encoder's own output; `mlct export --only embeddings` rewrites them in place, keeping everything else."""

from __future__ import annotations

import base64
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from mlct_export.manifest import embedding_prompts, refresh_text_embeddings

MODELS = Path(__file__).resolve().parents[2] / "public/models"
SHIPPED = json.loads((MODELS / "manifest.json").read_text())


def _decode(text: str) -> np.ndarray:
    return np.frombuffer(base64.b64decode(text), dtype="<f4")


def test_the_shipped_table_is_the_shipped_encoders_output():
    from mlct.inference.onnx_pipeline import OnnxPipeline

    table = SHIPPED["text_embeddings"]
    assert table["text_encoder_sha256"] == SHIPPED["models"]["text_encoder"]["sha256"]
    assert [e["prompt"] for e in table["entries"]] == embedding_prompts(SHIPPED)
    pipeline = OnnxPipeline(MODELS, threads=1)
    for entry in table["entries"]:
        tokens = pipeline.tokenize(entry["prompt"])
        (ours,) = pipeline._run(
            "text_encoder", input_ids=tokens.input_ids, attention_mask=tokens.attention_mask
        )
        stored = _decode(entry["embedding"])
        assert stored.shape == (SHIPPED["text"]["embedding_dim"],)
        assert entry["tokens"] == tokens.input_ids.shape[1]
        np.testing.assert_allclose(stored, ours.reshape(-1), atol=1e-6, err_msg=entry["prompt"])


def test_the_table_holds_the_unconditional_prompt_then_the_examples_once_each():
    manifest = {"text": {"unconditional_prompt": ""}, "examples": [" a b ", "c", "a b"]}
    assert embedding_prompts(manifest) == ["", "a b", "c"]


@pytest.mark.parametrize("stale", [True, False])
def test_refresh_rewrites_only_the_table(tmp_path: Path, stale: bool):
    folder = tmp_path / "models"
    shutil.copytree(MODELS, folder)
    manifest = json.loads((folder / "manifest.json").read_text())
    if stale:
        manifest["text_embeddings"]["entries"] = manifest["text_embeddings"]["entries"][:1]
    else:
        del manifest["text_embeddings"]
    (folder / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")
    refresh_text_embeddings(folder)
    after = json.loads((folder / "manifest.json").read_text())
    others = [k for k in SHIPPED if k != "text_embeddings"]
    # a table is rewritten where it stands; a new one goes last
    assert list(after) == (list(SHIPPED) if stale else [*others, "text_embeddings"])
    assert {k: v for k, v in after.items() if k != "text_embeddings"} == {
        k: v for k, v in SHIPPED.items() if k != "text_embeddings"
    }
    assert after["text_embeddings"] == SHIPPED["text_embeddings"]
