"""`mlct runs-from-models`: the shipped ONNX graphs back into PyTorch runs that compute the same."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
import pytest
import torch
from onnx import numpy_helper

from mlct.models.cluster import ClusterDictionary
from mlct.models.denoiser import LatentDenoiser
from mlct.models.runs import load_autoencoder, load_checkpoint, read_ct_run
from mlct.models.sampler import Schedule
from mlct_export.graphs import DecoderGraph, DenoiserGraph
from mlct_export.runs_from_models import runs_from_models

MODELS = Path(__file__).resolve().parents[2] / "public" / "models"


@pytest.fixture(scope="module")
def recovered(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("from_models")
    runs_from_models(MODELS, out)
    return out


def _session(name: str) -> ort.InferenceSession:
    return ort.InferenceSession(str(MODELS / name), providers=["CPUExecutionProvider"])


def test_the_decoder_decodes_as_the_shipped_graph(recovered):
    ae, _ = load_autoencoder(recovered / "ae")
    graph_inits = onnx.load(str(MODELS / "decoder.fp32.onnx")).graph.initializer
    inits = {i.name: numpy_helper.to_array(i) for i in graph_inits}
    graph = DecoderGraph(ae, inits["mean"], inits["std"]).eval()
    rng = np.random.default_rng(0)
    z = np.clip(rng.standard_normal((3, 4, 128)) * 0.4, -1, 1).astype(np.float32)
    for lengths in ([80, 120, 196], [20, 20, 61]):
        length = np.array(lengths, dtype=np.int64)
        ref = _session("decoder.fp32.onnx").run(None, {"latent": z, "length": length})[0]
        with torch.no_grad():
            got = graph(torch.from_numpy(z), torch.from_numpy(length)).numpy()
        np.testing.assert_allclose(got, ref, atol=2e-5)


def test_the_denoiser_and_the_clusters_compute_as_the_int8_graphs(recovered):
    ck = load_checkpoint(recovered / "ct" / "last.pt")
    den = LatentDenoiser(read_ct_run(ck["config"]).model, Schedule())
    den.load_state_dict(ck["ema"])
    graph = DenoiserGraph(den.eval())
    rng = np.random.default_rng(1)
    emb = rng.standard_normal((2, 384)).astype(np.float32)
    emb /= np.linalg.norm(emb, axis=1, keepdims=True)
    ref = ClusterDictionary.load(recovered / "ct" / "clusters.npz").reference(emb)
    np.testing.assert_allclose(ref, _session("cluster.fp32.onnx").run(None, {"embedding": emb})[0], atol=1e-5)
    feeds = {
        "sample": np.clip(rng.standard_normal((2, 4, 128)), -1, 1).astype(np.float32),
        "timestep": np.array([0.9, 0.05], np.float32),
        "embedding": emb,
        "omega": np.array([4.0, 0.0], np.float32),
        "reference": ref,
    }
    want = _session("denoiser.int8.onnx").run(None, feeds)[0]
    with torch.no_grad():
        got = graph(*(torch.from_numpy(v) for v in feeds.values())).numpy()
    np.testing.assert_allclose(got, want, atol=2e-5)


def test_the_encoder_is_marked_untrained_and_bad_folders_say_so(recovered, tmp_path):
    assert load_checkpoint(recovered / "ae" / "best.pt")["from_models"]["encoder"] == "untrained"
    with pytest.raises(FileNotFoundError, match="manifest.json is missing"):
        runs_from_models(tmp_path, tmp_path / "out")
    broken = tmp_path / "models"
    shutil.copytree(MODELS, broken, ignore=shutil.ignore_patterns("text_encoder*"))
    model = onnx.load(str(broken / "decoder.fp32.onnx"))
    keep = [i for i in model.graph.initializer if i.name != "ae.decoder.norm.weight"]
    del model.graph.initializer[:]
    model.graph.initializer.extend(keep)
    onnx.save(model, str(broken / "decoder.fp32.onnx"))
    with pytest.raises(ValueError, match="the graph lacks 1 weight"):
        runs_from_models(broken, tmp_path / "out")
