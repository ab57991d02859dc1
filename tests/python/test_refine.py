"""`mlct encode --refine-steps`: latents refined through the frozen decoder, on the grid, resumable."""

from __future__ import annotations

import json

import numpy as np
import pytest
from test_autoencoder import _run_config

from mlct.train.ae import encode_corpus, train
from mlct.train.refine import RefineConfig, refine_corpus


@pytest.fixture(scope="module")
def tiny_ae(tiny_corpus, tmp_path_factory):
    out = tmp_path_factory.mktemp("ae") / "run"
    train(_run_config(tiny_corpus, 20), out)
    return out


def test_refined_latents_lower_the_loss_stay_on_the_grid_and_keep_the_encoders_order(tiny_ae, tmp_path):
    encode_corpus(tiny_ae, None, tmp_path / "latents.npz")
    plain = np.load(tmp_path / "latents.npz")
    res = refine_corpus(tiny_ae, None, tmp_path / "refined.npz", RefineConfig(steps=15, lr=0.05, batch=4))
    refined = np.load(tmp_path / "refined.npz")
    assert res["loss_after"] < res["loss_before"]
    for key in ("ids", "splits", "lengths", "captions"):
        np.testing.assert_array_equal(refined[key], plain[key])
    z, levels = refined["latents"], int(refined["levels"])
    assert z.shape == plain["latents"].shape and np.abs(z).max() <= 1
    np.testing.assert_allclose(z * levels, np.round(z * levels), atol=1e-4)  # on the quantizer's grid
    assert np.abs(z - plain["latents"]).max() > 0  # moved from the encoder's latents
    assert json.loads(str(refined["refine"]))["steps"] == 15


def test_a_second_run_reuses_every_finished_batch_and_refuses_other_settings(tiny_ae, tmp_path):
    out = tmp_path / "refined.npz"
    first = refine_corpus(tiny_ae, None, out, RefineConfig(steps=5, batch=4))
    before = np.load(out)["latents"]
    parts = sorted((tmp_path / "refined.npz.parts").glob("*.npz"))
    assert parts, "each batch is kept as it is done"
    parts[0].unlink()  # as if killed before the last batch was written
    again = refine_corpus(tiny_ae, None, out, RefineConfig(steps=5, batch=4))
    np.testing.assert_allclose(np.load(out)["latents"], before, atol=1e-6)
    assert again["loss_after"] == pytest.approx(first["loss_after"], rel=1e-5)
    with pytest.raises(ValueError, match=r"refined with other settings \(steps\): delete it to start over"):
        refine_corpus(tiny_ae, None, out, RefineConfig(steps=6, batch=4))
    with pytest.raises(ValueError, match="--refine-steps must be at least 1"):
        refine_corpus(tiny_ae, None, tmp_path / "x.npz", RefineConfig(steps=0))


def test_decoding_an_encode_file_gives_the_reconstructions(tiny_ae, tiny_corpus, tmp_path):
    """The pairs bench's ceiling of a latents file (--latents) is decode(z) of each motion's own z."""
    from mlct.data.corpus import load_split, load_stats
    from mlct.models.reconstruction import decode_latents, reconstruct
    from mlct.models.runs import load_autoencoder

    encode_corpus(tiny_ae, None, tmp_path / "latents.npz")
    model, _ = load_autoencoder(tiny_ae)
    mean, std = load_stats(tiny_corpus)
    recs = load_split(tiny_corpus, "test")
    decoded = decode_latents(model, recs, "test", tmp_path / "latents.npz", mean, std)
    for got, want in zip(decoded, reconstruct(model, recs, mean, std), strict=True):
        np.testing.assert_allclose(got, want, atol=1e-4)
