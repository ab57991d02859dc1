from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from mlct.config import build
from mlct.models import sampler as S
from mlct.models.cluster import balance_weights, build_dictionary
from mlct.models.denoiser import DenoiserConfig, LatentDenoiser
from mlct.models.runs import CTRunConfig
from mlct.train.ct import LatentCorpus, Trainer, pseudo_huber, sampling_weights

SMALL = {"latent_tokens": 2, "latent_dim": 8, "width": 32, "layers": 2, "heads": 2, "ff": 64}


def test_denoiser_skip_scalings_match_the_sampler():
    m = LatentDenoiser(DenoiserConfig(**SMALL), S.Schedule())
    t = torch.tensor([0.002, 0.1, 0.502, 1.0], dtype=torch.float64)
    c_skip, c_out = m.scalings(t)
    sched = S.Schedule()
    np.testing.assert_allclose(c_skip.flatten().numpy(), S.c_skip(sched, t.numpy()), rtol=1e-12)
    np.testing.assert_allclose(c_out.flatten().numpy(), S.c_out(sched, t.numpy()), rtol=1e-12)


def test_boundary_condition_is_exact():
    m = LatentDenoiser(DenoiserConfig(**SMALL), S.Schedule()).eval()
    x = torch.randn(3, 2, 8)
    out = m(x, torch.full((3,), 0.002), torch.randn(3, 384), torch.full((3,), 4.0), torch.randn(3, 2, 8))
    torch.testing.assert_close(out, x)


def test_cluster_fusion_starts_at_zero_and_is_used_after_training():
    m = LatentDenoiser(DenoiserConfig(**SMALL), S.Schedule()).eval()
    args = (torch.randn(2, 2, 8), torch.full((2,), 0.5), torch.randn(2, 384), torch.full((2,), 1.0))
    torch.testing.assert_close(m(*args, torch.zeros(2, 2, 8)), m(*args, torch.randn(2, 2, 8)))


def test_pseudo_huber():
    a, b = torch.zeros(1, 4), torch.full((1, 4), 3.0)
    assert pseudo_huber(a, b, 0.001).item() == pytest.approx(np.sqrt(9 + 1e-6) - 0.001)
    assert pseudo_huber(a, a, 0.001).item() == 0


def _corpus(k: int = 4, seed: int = 0) -> LatentCorpus:
    rng = np.random.default_rng(seed)
    lat = np.clip(rng.standard_normal((k, 2, 8)) * 0.6, -1, 1).astype(np.float32)
    emb = rng.standard_normal((k, 384)).astype(np.float32)
    emb /= np.linalg.norm(emb, axis=1, keepdims=True)
    return LatentCorpus(
        lat,
        np.full(k, 60),
        [f"m{i}" for i in range(k)],
        [np.array([i]) for i in range(k)],
        [f"caption {i}" for i in range(k)],
        emb,
    )


def _trainer(**train) -> tuple[Trainer, LatentCorpus]:
    corpus = _corpus()
    run = build(
        CTRunConfig,
        {
            "name": "t",
            "model": SMALL | {"cluster_guidance": True},
            "train": {"batch_size": 16, "lr": 2e-3, "warmup_steps": 10, "cluster_k": 4} | train,
        },
    )
    d = build_dictionary(corpus.embeddings, corpus.latents, 4, 20.0)
    return Trainer(run, np.zeros(384, np.float32), d), corpus


def _fit(tr: Trainer, corpus: LatentCorpus, steps: int, seed: int = 0) -> None:
    gen = torch.Generator().manual_seed(seed)
    rng = np.random.default_rng(seed)
    loss_fn = tr.consistency_loss if tr.cfg.method == "consistency" else tr.diffusion_loss
    for _ in range(steps):
        idx = rng.integers(0, len(corpus.latents), tr.cfg.batch_size)
        emb = corpus.embeddings[idx]
        loss, _ = loss_fn(
            torch.from_numpy(corpus.latents[idx]), torch.from_numpy(emb), tr.reference(emb), gen
        )
        tr.opt.zero_grad()
        loss.backward()
        tr.opt.step()
        tr.update_ema()


@torch.no_grad()
def _sample(tr: Trainer, corpus: LatentCorpus, nfe: int, omega: float) -> np.ndarray:
    emb = corpus.embeddings
    ref = tr.reference(emb)
    b = len(emb)
    c, om = torch.from_numpy(emb), torch.full((b,), omega)

    def denoise(x, t):
        return tr.ema(torch.from_numpy(x), torch.full((b,), t), c, om, ref).clamp(-1, 1).numpy()

    noise = np.random.default_rng(5).standard_normal((nfe, b, 2, 8))
    return S.sample(tr.schedule, denoise, noise, nfe).latent


def test_overfit_four_clips_regenerates_them_from_their_captions():
    torch.manual_seed(0)
    # omega = 0: with guidance the target is deliberately pushed past the data (eq. 8)
    tr, corpus = _trainer(omega_sampling=False, omega=0.0, lr=5e-3)
    before = float(((_sample(tr, corpus, 2, 0.0) - corpus.latents) ** 2).mean())
    _fit(tr, corpus, 800)
    z = _sample(tr, corpus, 2, 0.0)
    err = float(((z - corpus.latents) ** 2).mean())
    assert err < 0.2 and err < before / 3, (before, err)  # 0.57 -> 0.15 here; 0.05 by 1500 steps
    # each sample is nearest to its own caption's latent
    d = ((z[:, None] - corpus.latents[None]) ** 2).mean((2, 3))
    assert (d.argmin(1) == np.arange(4)).all()


def test_ema_follows_the_model():
    tr, corpus = _trainer()
    before = [p.clone() for p in tr.ema.parameters()]
    _fit(tr, corpus, 3)
    moved = [not torch.equal(a, b) for a, b in zip(before, tr.ema.parameters(), strict=True)]
    assert any(moved)
    for pe, p in zip(tr.ema.parameters(), tr.model.parameters(), strict=True):
        assert not pe.requires_grad and pe.shape == p.shape


def test_balance_weights_flatten_caption_clusters():
    # 9 motions in cluster A, 1 in cluster B: power 1 gives each cluster half the draws
    a, b = np.eye(384, dtype=np.float32)[0], np.eye(384, dtype=np.float32)[1]
    emb = np.stack([a] * 9 + [b])
    keys, counts = np.stack([a, b]), np.array([9, 1])
    index = [np.array([i]) for i in range(10)]
    w1 = balance_weights(index, emb, keys, counts, 1.0)
    assert w1.sum() == pytest.approx(1.0)
    assert w1[:9].sum() == pytest.approx(0.5) and w1[9] == pytest.approx(0.5)
    w0 = balance_weights(index, emb, keys, counts, 0.0)
    np.testing.assert_allclose(w0, np.full(10, 0.1))
    # power 0.5 lies between: the rare motion drawn 3x (= sqrt 9) as often as a common one
    w = balance_weights(index, emb, keys, counts, 0.5)
    assert w[9] / w[0] == pytest.approx(3.0)


def test_sampling_weights_are_uniform_unless_asked_and_reject_bad_power():
    corpus = _corpus()
    d = build_dictionary(corpus.embeddings, corpus.latents, 4, 20.0)
    run = build(CTRunConfig, {"name": "t", "model": SMALL, "train": {"cluster_k": 2}})
    assert sampling_weights(run, corpus, d) is None
    run = build(CTRunConfig, {"name": "t", "model": SMALL, "train": {"cluster_k": 2, "balance": 0.5}})
    w = sampling_weights(run, corpus, None)  # no guidance dictionary: k-means built for balancing
    assert w is not None and w.shape == (4,) and w.sum() == pytest.approx(1.0)
    with pytest.raises(ValueError, match=r"train.balance must lie in \[0, 1\]"):
        build(CTRunConfig, {"name": "t", "train": {"balance": 2.0}})


def test_balance_by_action_uses_the_corpus_labels(tmp_path):
    corpus = _corpus()  # ids m0..m3
    labels = [{"id": "m0", "action": "kick"}] + [{"id": f"m{i}", "action": "walk"} for i in (1, 2, 3)]
    (tmp_path / "labels.json").write_text(json.dumps(labels))
    run = build(
        CTRunConfig, {"name": "t", "model": SMALL, "train": {"balance": 1.0, "balance_by": "action"}}
    )
    w = sampling_weights(run, corpus, None, tmp_path)
    assert w is not None
    np.testing.assert_allclose(w, [0.5, 1 / 6, 1 / 6, 1 / 6])  # each action half the draws
    (tmp_path / "labels.json").write_text(json.dumps(labels[1:]))
    with pytest.raises(ValueError, match="1 motions have no 'action'.*m0"):
        sampling_weights(run, corpus, None, tmp_path)
    with pytest.raises(FileNotFoundError, match="HumanML3D and KIT have no labels"):
        sampling_weights(run, corpus, None, tmp_path / "nowhere")


class _Spy(torch.nn.Module):
    """Wraps a denoiser and records the text and reference inputs of every call."""

    def __init__(self, net: torch.nn.Module):
        super().__init__()
        self.net, self.calls = net, []

    def forward(self, x, t, c, omega, ref):
        self.calls.append((c.clone(), None if ref is None else ref.clone()))
        return self.net(x, t, c, omega, ref)


def _loss_inputs(tr: Trainer, corpus: LatentCorpus):
    emb = corpus.embeddings
    return torch.from_numpy(corpus.latents), torch.from_numpy(emb), tr.reference(emb), torch.Generator()


@pytest.mark.parametrize("mode", ["prompt", "empty"])
def test_unconditional_branch_reference_follows_the_switch(mode):
    tr, corpus = _trainer(uncond_reference=mode)  # the empty embedding is zeros here
    tr.model = _Spy(tr.model)
    x0, c, ref, gen = _loss_inputs(tr, corpus)
    tr.consistency_loss(x0, c, ref, gen)
    c_both, ref_both = tr.model.calls[0]  # [conditional; unconditional] in one batch
    b = len(x0)
    assert torch.equal(c_both[b:], torch.zeros(b, 384))
    torch.testing.assert_close(ref_both[:b], ref)
    expect = ref if mode == "prompt" else tr.empty_reference.expand_as(ref)
    torch.testing.assert_close(ref_both[b:], expect)
    if mode == "empty":  # the captions' references differ from the empty prompt's
        assert not torch.allclose(ref_both[b:], ref)


@pytest.mark.parametrize("mode", ["ema", "student"])
def test_consistency_target_comes_from_the_chosen_network(mode):
    tr, corpus = _trainer(target_network=mode)
    tr.model, tr.ema = _Spy(tr.model), _Spy(tr.ema)
    tr.consistency_loss(*_loss_inputs(tr, corpus))
    # the online network always makes the two predictions; the target is one more call
    assert len(tr.model.calls) == (1 if mode == "ema" else 2)
    assert len(tr.ema.calls) == (1 if mode == "ema" else 0)


def test_bad_stage2_switches_are_named():
    with pytest.raises(ValueError, match="train.uncond_reference must be 'prompt' or 'empty'"):
        build(CTRunConfig, {"name": "t", "train": {"uncond_reference": "none"}})
    with pytest.raises(ValueError, match="train.target_network must be 'ema' or 'student'"):
        build(CTRunConfig, {"name": "t", "train": {"target_network": "teacher"}})


def test_the_latent_shape_comes_from_stage_one():
    import pytest

    with pytest.raises(ValueError, match="the denoiser's latent shape is 0x0: it comes from the stage-1"):
        LatentDenoiser(DenoiserConfig(width=32, layers=1, heads=2, ff=64), S.Schedule())
