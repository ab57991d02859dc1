"""Step 1 of `mlct export`: the four PyTorch graphs of a stage-2 run traced to ONNX (opset 17), then
optimised once with onnxruntime's basic passes (web_optimize) instead of in every browser at load."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import onnx
import torch
from tqdm import tqdm

from mlct.inference.generate import Generator
from mlct_export.decoder_trim import trim_decoder_file
from mlct_export.graphs import ClusterGraph, DecoderGraph, DenoiserGraph
from mlct_export.web_optimize import optimize_file

OPSET = 17
MODEL_KEYS = ("text_encoder", "cluster", "denoiser", "decoder")
TRACE_PROMPT = "a person waves the right hand"


@dataclass(frozen=True)
class Traced:
    """The fp32 graphs on disk and the PyTorch modules they were traced from (for parity)."""

    files: dict[str, Path]
    cluster: ClusterGraph
    denoiser: DenoiserGraph
    decoder: DecoderGraph


def export_graph(
    module: torch.nn.Module,
    args: tuple,
    path: Path,
    inputs: list[str],
    outputs: list[str],
    dynamic: dict[str, dict[int, str]],
) -> None:
    torch.backends.mha.set_fastpath_enabled(False)  # the fused path cannot be traced (TOOLCHAIN.md)
    module.eval()
    with torch.no_grad():
        torch.onnx.export(
            module,
            args,
            str(path),
            input_names=inputs,
            output_names=outputs,
            dynamic_axes=dynamic,
            opset_version=OPSET,
            dynamo=False,
            do_constant_folding=True,
        )
    onnx.checker.check_model(onnx.load(str(path)))


def _trace_text_encoder(gen: Generator, path: Path) -> None:
    ids = gen.text.tokenize([TRACE_PROMPT])[0]
    batch_tokens = {0: "batch", 1: "tokens"}
    export_graph(
        gen.text.model,
        (ids["input_ids"], ids["attention_mask"]),
        path,
        ["input_ids", "attention_mask"],
        ["embedding"],
        {"input_ids": batch_tokens, "attention_mask": batch_tokens, "embedding": {0: "batch"}},
    )


def _trace_cluster(gen: Generator, emb: torch.Tensor, path: Path) -> ClusterGraph:
    assert gen.dictionary is not None
    cluster = ClusterGraph(gen.dictionary.keys, gen.dictionary.values, gen.dictionary.scale)
    export_graph(
        cluster,
        (emb,),
        path,
        ["embedding"],
        ["reference"],
        {"embedding": {0: "batch"}, "reference": {0: "batch"}},
    )
    return cluster


def _trace_denoiser(gen: Generator, emb: torch.Tensor, cluster: ClusterGraph, path: Path) -> DenoiserGraph:
    den = DenoiserGraph(gen.model)
    n, d = gen.run.model.latent_tokens, gen.run.model.latent_dim
    names = ["sample", "timestep", "embedding", "omega", "reference"]
    args = (torch.randn(1, n, d), torch.tensor([0.5]), emb, torch.tensor([4.0]), cluster(emb))
    export_graph(den, args, path, names, ["denoised"], {k: {0: "batch"} for k in [*names, "denoised"]})
    return den


def _trace_decoder(gen: Generator, path: Path) -> DecoderGraph:
    dec = DecoderGraph(gen.ae, gen.mean, gen.std)
    n, d = gen.run.model.latent_tokens, gen.run.model.latent_dim
    export_graph(
        dec,
        (torch.rand(1, n, d) * 2 - 1, torch.tensor([80])),
        path,
        ["latent", "length"],
        ["joints"],
        {"latent": {0: "batch"}, "length": {0: "batch"}, "joints": {0: "batch", 1: "frames"}},
    )
    return dec


def trace_graphs(gen: Generator, work: Path) -> Traced:
    """fp32 ONNX graphs of the run in `work`, optimised as they ship (everything after measures these)."""
    files = {k: work / f"{k}.fp32.onnx" for k in MODEL_KEYS}
    _trace_text_encoder(gen, files["text_encoder"])
    emb = torch.from_numpy(gen.text.encode([TRACE_PROMPT]))
    cluster = _trace_cluster(gen, emb, files["cluster"])
    denoiser = _trace_denoiser(gen, emb, cluster, files["denoiser"])
    decoder = _trace_decoder(gen, files["decoder"])
    # ~12-15 % less session-creation time in the browser, outputs unchanged (web_optimize.py)
    for p in tqdm(files.values(), desc="optimise graphs", unit="model"):
        optimize_file(p, p)
    # queries past the asked length sliced off inside the graph: joints unchanged, a 4 s motion
    # decodes in about half the time (decoder_trim.py)
    trim_decoder_file(files["decoder"], files["decoder"])
    return Traced(files, cluster, denoiser, decoder)
