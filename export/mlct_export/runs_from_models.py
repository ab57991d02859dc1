"""Shipped ONNX models back into PyTorch run folders: `mlct runs-from-models`.

A stage-2 recipe change (new captions, embedding augmentation) needs the PyTorch weights of the
shipped denoiser and decoder, and `runs/` is never committed. The exported graphs hold every
weight: fp32 initializers keep their module names (`ae.decoder.latent_in.bias`), the weights of
a MatMul are stored transposed under a traced name (`onnx::MatMul_1658`) and are found through
the node that reads them (`/decoder/latent_in/MatMul` reads latent_in.weight^T; a self-attention
MatMul reads in_proj_weight^T); the int8 denoiser's MatMul weights are blockwise int8 with one
fp32 scale per block (export/mlct_export/quantize.py), read back as q * s. So the denoiser comes
back as the int8 model computes it, not as the fp32 weights it was quantized from.

The stage-1 encoder is not shipped (the browser only decodes): the stage-1 folder holds the
shipped decoder and a freshly initialised encoder, marked `encoder: untrained`, to be fitted to
the frozen decoder (`train.freeze_decoder`, configs/history/ae_cpu_v6_refit.yaml) before `mlct encode`.
"""

from __future__ import annotations

import argparse
import hashlib
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import onnx
import torch
from onnx import numpy_helper

from mlct.config import load_config, to_dict
from mlct.models.autoencoder import MotionAutoencoder
from mlct.models.cluster import ClusterDictionary
from mlct.models.denoiser import LatentDenoiser
from mlct.models.runs import AERunConfig, CTRunConfig
from mlct.models.sampler import Schedule
from mlct.train.loop import save_checkpoint


def _module_path(node_name: str, prefix: str) -> str:
    """'/decoder/head/head.0/MatMul' -> 'head.0' (prefix 'decoder'): torch.onnx names a node by
    its module scopes, and a child of a container repeats the container's name ('head/head.0')."""
    parts = [p for p in node_name.split("/") if p][:-1]
    if not parts or parts[0] != prefix:
        return ""
    out: list[str] = []
    for p in parts[1:]:
        if out and p.startswith(out[-1] + "."):
            out[-1] = p
        else:
            out.append(p)
    return ".".join(out)


def initializers(path: Path) -> dict[str, np.ndarray]:
    return {i.name: numpy_helper.to_array(i) for i in onnx.load(str(path)).graph.initializer}


def graph_weights(path: Path, prefix: str, strip: str) -> dict[str, np.ndarray]:
    """Every weight of an exported graph under its torch parameter name (without `strip`); the
    traced names (`onnx::...`) stay as they are."""
    model = onnx.load(str(path))
    inits = {i.name: numpy_helper.to_array(i) for i in model.graph.initializer}
    produced = {o: n for n in model.graph.node for o in n.output}

    def value(name: str) -> np.ndarray | None:
        if name in inits:
            return inits[name]
        node = produced.get(name)  # int8 chain: Cast(q) -> Mul(., s) -> Reshape(., shape)
        if node is not None and node.op_type == "Reshape":
            mul = produced.get(node.input[0])
            if mul is not None and mul.op_type == "Mul":
                cast = produced.get(mul.input[0])
                if cast is not None and cast.op_type == "Cast" and cast.input[0] in inits:
                    q = inits[cast.input[0]].astype(np.float32)
                    return (q * inits[mul.input[1]]).reshape(inits[node.input[1]])
        return None

    out = {k[len(strip) :] if k.startswith(strip) else k: v for k, v in inits.items()}
    for node in model.graph.node:
        if node.op_type != "MatMul":
            continue
        w = value(node.input[1])
        module = _module_path(node.name, prefix)
        if w is None or not module:
            continue
        last = module.split(".")[-1]
        out[f"{module}.in_proj_weight" if last in ("self_attn", "attn") else f"{module}.weight"] = w.T.copy()
    return out


def _load(module: torch.nn.Module, weights: dict[str, np.ndarray], what: str, prefix: str = "") -> None:
    """Fill `module` from `weights` (keys relative to `prefix`); every parameter must be found."""
    state = module.state_dict()
    missing = []
    for k in state:
        if not k.startswith(prefix):
            continue
        src = weights.get(k[len(prefix) :])
        if src is None:
            missing.append(k)
            continue
        if tuple(src.shape) != tuple(state[k].shape):
            raise ValueError(f"{what}: {k} is {tuple(src.shape)} in the graph, {tuple(state[k].shape)} here")
        state[k] = torch.from_numpy(np.array(src, dtype=np.float32))
    if missing:
        raise ValueError(f"{what}: the graph lacks {len(missing)} weight(s), e.g. {missing[0]}")
    module.load_state_dict(state)


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _decoder_run(decoder: Path, ae_run: AERunConfig, out: Path, provenance: dict) -> Path:
    """out/best.pt: the shipped decoder and a freshly initialised encoder."""
    torch.manual_seed(0)  # the untrained encoder's initial weights
    ae = MotionAutoencoder(ae_run.model)
    dec = graph_weights(decoder, "decoder", "ae.decoder.")
    # the frame queries are traced folded, queries + query_pos (zero for learned queries), under a
    # traced name: the one initializer of their shape
    shape = tuple(ae.decoder.queries.shape)
    folded = [v for k, v in dec.items() if k.startswith("onnx::") and v.shape == shape]
    if len(folded) != 1:
        raise ValueError(f"{decoder}: expected one {shape} query table, found {len(folded)}")
    dec["queries"] = folded[0] - ae.decoder.query_pos.numpy()
    _load(ae, dec, str(decoder), prefix="decoder.")
    out.mkdir(parents=True, exist_ok=True)
    extra = provenance | {"encoder": "untrained", "decoder_sha256": _sha(decoder)}
    save_checkpoint(out / "best.pt", {"model": ae.state_dict(), "step": 0, "config": to_dict(ae_run),
                                      "from_models": extra})
    (out / "config.json").write_text(json.dumps(to_dict(ae_run), indent=2))
    return out


def _cluster_dictionary(cluster: Path, tokens: int, dim: int) -> ClusterDictionary:
    """The cluster graph, softmax(scale * c @ keys^T) @ values, with keys stored transposed."""
    cl = initializers(cluster)
    values = cl["values"]
    keys_t = [v for k, v in cl.items() if k != "values" and v.ndim == 2 and v.shape[1] == values.shape[0]]
    scales = [float(v) for v in cl.values() if v.ndim == 0 and v.dtype == np.float32]
    if len(keys_t) != 1 or len(scales) != 1:
        raise ValueError(f"{cluster}: not the cluster graph export writes (keys, values, scale)")
    k = values.shape[0]
    return ClusterDictionary(keys_t[0].T.copy(), values.reshape(k, tokens, dim), scales[0],
                             np.ones(k, dtype=np.int64))


def runs_from_models(
    models: Path, out: Path, ct_config: str | None = None, ae_config: str | None = None, data: str = ""
) -> dict[str, Path]:
    """Write out/ae (decoder + untrained encoder) and out/ct (denoiser, its EMA copy, clusters)."""
    if not (models / "manifest.json").exists():
        raise FileNotFoundError(f"{models / 'manifest.json'} is missing: name an exported models folder")
    manifest = json.loads((models / "manifest.json").read_text())
    ct_run = load_config(CTRunConfig, ct_config or manifest["name"].removeprefix("mlct-"))
    ae_run = load_config(AERunConfig, ae_config or Path(ct_run.ae_run).name)
    if data:
        ae_run = replace(ae_run, data=data)
    files = {k: models / v["file"] for k, v in manifest["models"].items()}
    provenance = {"models": str(models), "manifest": manifest["name"], "created": manifest["created"]}
    ae_dir = _decoder_run(files["decoder"], ae_run, out / "ae", provenance)

    lat = manifest["latent"]
    model = replace(ct_run.model, latent_tokens=lat["tokens"], latent_dim=lat["dim"])
    ct_run = replace(ct_run, ae_run=str(ae_dir), latents="", model=model)
    den = LatentDenoiser(ct_run.model, Schedule())
    _load(den, graph_weights(files["denoiser"], "model", "model."), str(files["denoiser"]))
    ct_dir = out / "ct"
    ct_dir.mkdir(parents=True, exist_ok=True)
    extra = provenance | {"denoiser_sha256": _sha(files["denoiser"])}
    state = den.state_dict()
    save_checkpoint(ct_dir / "last.pt", {"model": state, "ema": state, "step": 0, "config": to_dict(ct_run),
                                         "from_models": extra})
    (ct_dir / "config.json").write_text(json.dumps(to_dict(ct_run), indent=2))
    _cluster_dictionary(files["cluster"], lat["tokens"], lat["dim"]).save(ct_dir / "clusters.npz")
    return {"ae": ae_dir, "ct": ct_dir}


def _cmd(args: argparse.Namespace) -> int:
    dirs = runs_from_models(
        Path(args.models), Path(args.out), args.ct_config, args.ae_config, args.data or ""
    )
    print(f"runs-from-models: decoder + untrained encoder in {dirs['ae']}; "
          f"denoiser and clusters in {dirs['ct']}")
    return 0


def add_subcommands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("runs-from-models", help="shipped ONNX models -> PyTorch run folders (to train on)")
    p.add_argument("--models", default="public/models", help="an exported models folder (manifest.json)")
    p.add_argument("--out", required=True, help="folder for the two runs (OUT/ae, OUT/ct)")
    p.add_argument("--ct-config", help="the stage-2 config of the export (default: from the manifest's name)")
    p.add_argument("--ae-config", help="the stage-1 config (default: the stage-2 config's ae_run name)")
    p.add_argument("--data", help="the corpus the autoencoder run names (default: its config's)")
    p.set_defaults(func=_cmd)
