"""The corpus' training captions embedded by a models folder's own text encoder (the int8 graph the
browser runs, with its tokenizer): what the label table (mlct_export.label_table) is built from."""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

Encode = Callable[[list[str]], np.ndarray]  # batch of texts -> (N, D) unit vectors


def unit(x: np.ndarray) -> np.ndarray:
    """Rows scaled to length 1, in their own dtype (the table's float32 embeddings stay float32)."""
    return x / np.maximum(np.linalg.norm(x, axis=-1, keepdims=True), 1e-12)


@dataclass(frozen=True)
class Captions:
    texts: list[str]  # distinct (text, action, style) triples of the train split
    actions: list[str]
    styles: list[str]


def training_captions(data: Path) -> Captions:
    """The distinct caption texts of the train split, each with its motion's action and style."""
    from mlct.data.corpus import parse_text_file

    labels_path = data / "labels.json"
    if not labels_path.is_file():
        raise FileNotFoundError(f"{labels_path} is missing: build the corpus with `mlct prepare-data`")
    labels = {r["id"]: r for r in json.loads(labels_path.read_text(encoding="utf-8"))}
    ids = (data / "train.txt").read_text(encoding="utf-8").split()
    seen: dict[tuple[str, str, str], None] = {}
    for mid in ids:
        row, text_file = labels.get(mid), data / "texts" / f"{mid}.txt"
        if row is None or not row.get("action") or not text_file.is_file():
            continue
        for caption, _, _ in parse_text_file(text_file):
            seen[(caption, row["action"], row.get("style") or "normal")] = None
    if not seen:
        raise ValueError(f"{data}: no labelled training captions; build it with `mlct prepare-data`")
    texts, actions, styles = (list(x) for x in zip(*seen, strict=True))
    return Captions(texts, actions, styles)


def shipped_encoder(models: Path, threads: int) -> Encode:
    """Batch encoding with the models folder's text encoder: its (B, D) output if it has one named
    'embedding', else the masked mean of its (B, L, D) token states (sentence-transformers' pooling)."""
    import onnxruntime as ort
    from tokenizers import Tokenizer

    manifest = json.loads((models / "manifest.json").read_text(encoding="utf-8"))
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    opts.log_severity_level = 3
    path = models / manifest["models"]["text_encoder"]["file"]
    session = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
    tokenizer = Tokenizer.from_file(str(models / manifest["text"]["tokenizer"]))
    tokenizer.no_padding()
    tokenizer.enable_truncation(max_length=int(manifest["text"]["max_tokens"]))
    inputs = {i.name for i in session.get_inputs()}
    outputs = session.get_outputs()
    pooled = next((o.name for o in outputs if o.name == "embedding"), None)
    tokens = next((o.name for o in outputs if len(o.shape) == 3), None)
    if pooled is None and tokens is None:
        raise ValueError(f"{path}: the graph has neither an 'embedding' nor a (batch, tokens, dim) output")

    def encode(texts: list[str]) -> np.ndarray:
        enc = tokenizer.encode_batch(texts)
        width = max(len(e.ids) for e in enc)
        ids = np.zeros((len(enc), width), np.int64)
        mask = np.zeros((len(enc), width), np.int64)
        for i, e in enumerate(enc):
            ids[i, : len(e.ids)], mask[i, : len(e.ids)] = e.ids, 1
        feeds = {"input_ids": ids, "attention_mask": mask}
        if "token_type_ids" in inputs:
            feeds["token_type_ids"] = np.zeros_like(ids)
        if pooled is not None:
            return unit(session.run([pooled], feeds)[0])
        hidden = session.run([tokens], feeds)[0]
        m = mask[..., None].astype(np.float32)
        return unit((hidden * m).sum(1) / np.maximum(m.sum(1), 1e-9))

    return encode


def encode_all(encode: Encode, texts: Sequence[str], batch: int = 64) -> np.ndarray:
    return np.concatenate([encode(list(texts[s : s + batch])) for s in range(0, len(texts), batch)])
