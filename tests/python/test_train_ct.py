"""`mlct train-ct` end to end on a tiny latent corpus: resume, warm start and the training grid."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from conftest import interrupt_training_at

from mlct.config import build
from mlct.models import sampler as S
from mlct.models.runs import CTRunConfig, load_checkpoint
from mlct.train.ct import Trainer, train

SMALL = {"latent_tokens": 2, "latent_dim": 8, "width": 32, "layers": 2, "heads": 2, "ff": 64}


@pytest.fixture(scope="module")
def ae_run(tmp_path_factory):
    """An autoencoder run folder holding only what stage 2 reads: latents.npz (8 train, 4 val)."""
    root = tmp_path_factory.mktemp("ae")
    rng = np.random.default_rng(0)
    n = 12
    np.savez(
        root / "latents.npz",
        ids=np.array([f"m{i}" for i in range(n)]),
        splits=np.array(["train"] * 8 + ["val"] * 4),
        lengths=np.full(n, 60),
        latents=np.clip(rng.standard_normal((n, 2, 8)) * 0.5, -1, 1).astype(np.float32),
        captions=np.array([f"a person waves {i} times\na person moves {i}" for i in range(n)]),
        kind=np.array("quantized"),
        levels=np.array(256),
    )
    return root


class _Recorder(torch.nn.Module):
    """Wraps a denoiser and records the noisy input and the time of every call."""

    def __init__(self, net: torch.nn.Module):
        super().__init__()
        self.net, self.calls = net, []

    def forward(self, x, t, c, omega, ref):
        self.calls.append((x.detach().clone(), t.detach().clone()))
        return self.net(x, t, c, omega, ref)


def _run(ae_run, **train_overrides) -> CTRunConfig:
    train_cfg = {
        "batch_size": 8, "lr": 1e-3, "warmup_steps": 2, "max_steps": 20, "cluster_k": 4,
        "eval_every": 1000, "ckpt_every": 5, "log_every": 5, "threads": 1,
    } | train_overrides
    return build(CTRunConfig, {"name": "tiny", "ae_run": str(ae_run), "model": SMALL, "train": train_cfg})


def test_resume_continues_the_ema_and_the_optimizer(ae_run, tmp_path, monkeypatch):
    import mlct.train.ct as T

    out = tmp_path / "run"
    undo = interrupt_training_at(monkeypatch, T, 10)
    with pytest.raises(KeyboardInterrupt):
        train(_run(ae_run), out)
    undo()
    assert load_checkpoint(out / "last.pt")["step"] == 10
    train(_run(ae_run), out)
    resumed = load_checkpoint(out / "last.pt")
    train(_run(ae_run), tmp_path / "straight")
    straight = load_checkpoint(tmp_path / "straight" / "last.pt")
    assert resumed["step"] == straight["step"] == 20
    for part in ("model", "ema"):
        for k in straight[part]:
            torch.testing.assert_close(resumed[part][k], straight[part][k], atol=1e-6, rtol=1e-5)
    for k, st in straight["optimizer"]["state"].items():
        torch.testing.assert_close(resumed["optimizer"]["state"][k]["exp_avg_sq"], st["exp_avg_sq"])
        assert resumed["optimizer"]["state"][k]["step"] == st["step"] == 20


def test_warm_start_takes_the_weights_and_the_clusters_but_not_the_step(ae_run, tmp_path, capsys):
    src = tmp_path / "src"
    train(_run(ae_run, max_steps=10), src)
    out = tmp_path / "warm"
    train(_run(ae_run, max_steps=0, init_from=str(src)), out)  # zero steps: exactly the loaded weights
    assert f"warm start from {src}" in capsys.readouterr().out
    a, b = load_checkpoint(src / "last.pt"), load_checkpoint(out / "last.pt")
    assert b["step"] == 0 and b["optimizer"]["state"] == {}
    for part in ("model", "ema"):
        for k in a[part]:
            torch.testing.assert_close(b[part][k], a[part][k], rtol=0, atol=0)
    assert (out / "clusters.npz").read_bytes() == (src / "clusters.npz").read_bytes()
    # and it trains on from there
    train(_run(ae_run, max_steps=3, init_from=str(src)), out)
    assert load_checkpoint(out / "last.pt")["step"] == 3


def test_warm_start_onto_another_autoencoders_latents_rebuilds_the_cluster_values(ae_run, tmp_path, capsys):
    import shutil

    from mlct.models.cluster import ClusterDictionary

    src = tmp_path / "src"
    train(_run(ae_run, max_steps=2), src)
    other_ae = tmp_path / "ae2"
    other_ae.mkdir()
    z = dict(np.load(ae_run / "latents.npz"))
    z["latents"] = z["latents"] * 0.5  # a fine-tuned autoencoder: the same clips, other latents
    np.savez(other_ae / "latents.npz", **z)
    if (ae_run / "cache").exists():
        shutil.copytree(ae_run / "cache", other_ae / "cache")
    out = tmp_path / "warm"
    train(_run(other_ae, max_steps=0, init_from=str(src)), out)
    assert "the cluster values are rebuilt" in capsys.readouterr().out
    theirs, ours = ClusterDictionary.load(src / "clusters.npz"), ClusterDictionary.load(out / "clusters.npz")
    np.testing.assert_allclose(ours.keys, theirs.keys, atol=1e-6)  # same captions, same seed
    np.testing.assert_allclose(ours.values, 0.5 * theirs.values, atol=1e-6)


def test_warm_start_errors_are_named(ae_run, tmp_path):
    with pytest.raises(FileNotFoundError, match="train.init_from: .*nowhere is missing"):
        train(_run(ae_run, init_from=str(tmp_path / "nowhere")), tmp_path / "a")
    src = tmp_path / "src"
    train(_run(ae_run, max_steps=2), src)
    wider = build(
        CTRunConfig,
        {"name": "w", "ae_run": str(ae_run), "model": SMALL | {"width": 48},
         "train": {"max_steps": 1, "cluster_k": 4, "init_from": str(src), "threads": 1}},
    )
    with pytest.raises(ValueError, match="do not fit this run's model config"):
        train(wider, tmp_path / "b")


def test_refined_grid_contains_the_samplers_and_is_where_training_draws(ae_run):
    sampler_grid = np.array(S.Schedule().grid)
    run = _run(ae_run, grid_refine=4)
    tr = Trainer(run, np.zeros(384, np.float32), None)
    fine = tr.grid.t.double().numpy()
    assert len(fine) == 97
    np.testing.assert_allclose(fine[::4], sampler_grid, rtol=1e-6)
    assert np.all(np.diff(fine) > 0)

    tr.model = spy = _Recorder(tr.model)
    b = 512
    x0 = torch.zeros(b, 2, 8)
    c = torch.zeros(b, 384)
    tr.consistency_loss(x0, c, None, torch.Generator().manual_seed(0))
    t = spy.calls[0][1][:b].double().numpy()  # the conditional half's times
    on_fine = np.abs(t[:, None] - fine[None].astype(np.float32)).min(1) < 1e-6
    on_sampler = np.abs(t[:, None] - sampler_grid[None].astype(np.float32)).min(1) < 1e-6
    assert on_fine.all() and not on_sampler.all()  # times between the sampler's points are drawn
    assert 0.1 < on_sampler.mean() < 0.4  # about 1 in 4


def test_consistency_only_switches_are_refused_for_diffusion():
    switches = (
        ("grid_refine", 4), ("target_network", "student"), ("uncond_reference", "empty"), ("cfg_t_max", 0.5),
        ("discretisation", "ict"), ("time_sampling", "lognormal"), ("huber_norm", "vector"),
        ("loss_weight", "dsigma"),
    )
    for key, value in switches:
        with pytest.raises(ValueError, match=f"train.{key}=.*not used by method: diffusion"):
            build(CTRunConfig, {"name": "t", "train": {"method": "diffusion", key: value}})
    with pytest.raises(ValueError, match="train.grid_refine must be an integer >= 1"):
        build(CTRunConfig, {"name": "t", "train": {"grid_refine": 0}})
    with pytest.raises(ValueError, match=r"train.cfg_t_max must lie in \(0, 1\]"):
        build(CTRunConfig, {"name": "t", "train": {"cfg_t_max": 0.0}})


@pytest.mark.parametrize("t_max", [1.0, 0.3])
def test_guidance_interval_keeps_the_data_target_above_it(ae_run, t_max):
    """The target network sees x_s, the DPM-Solver step taken with x_hat: with omega > 0, x_hat
    differs from x_eps exactly where t_i <= cfg_t_max."""
    run = _run(ae_run, cfg_t_max=t_max, omega_sampling=False, omega=4.0, target_network="student")
    tr = Trainer(run, np.zeros(384, np.float32), None)
    tr.model = spy = _Recorder(tr.model)  # student target: the same network evaluates the target
    b = 256
    x0 = torch.full((b, 2, 8), 0.5)
    gen = torch.Generator().manual_seed(1)
    tr.consistency_loss(x0, torch.zeros(b, 384), None, gen)
    (x_both, t_both), (x_s, s) = spy.calls
    t, x_t = t_both[:b], x_both[:b]
    # the same step taken with x_hat = x_eps: where they agree, the target was not guided
    g = tr.grid
    i = torch.searchsorted(g.t, t)
    h = (g.lam[i - 1] - g.lam[i])[:, None, None]
    ratio = (g.sigma[i - 1] / g.sigma[i])[:, None, None]
    plain = ratio * x_t - g.alpha[i - 1][:, None, None] * torch.expm1(-h) * x0
    guided = (x_s - plain).flatten(1).abs().max(1).values > 1e-5
    assert torch.equal(guided, t <= t_max)
    assert guided.any() and (t_max == 1.0 or (~guided).any())


def test_ict_curriculum_doubles_the_grid_from_n_start_to_n_end():
    from mlct.train.ct import grid_size

    cfg = build(CTRunConfig, {"name": "t", "train": {"discretisation": "ict", "n_start": 10, "n_end": 1280,
                                                     "max_steps": 8000}}).train
    # K' = floor(8000 / (log2(128) + 1)) = 1000 steps per stage
    sizes = [grid_size(k, cfg, S.Schedule()) for k in (0, 999, 1000, 2500, 6999, 7000, 7999, 20000)]
    assert sizes == [11, 11, 21, 41, 641, 1281, 1281, 1281]
    fixed = build(CTRunConfig, {"name": "t", "train": {"grid_refine": 4}}).train
    assert grid_size(0, fixed, S.Schedule()) == grid_size(10**6, fixed, S.Schedule()) == 97


def test_lognormal_sampling_and_dsigma_weights_follow_ict(ae_run):
    """p(i) integrates a lognormal over the noise-to-signal ratio sigma/alpha between adjacent
    points (truncated to the grid): the mass below exp(mean) is the normal's from the grid's
    smallest ratio to its median; the weights are 1/d(sigma/alpha) with mean 1 under p, so they
    are largest near t = eps."""
    from scipy.stats import norm

    from mlct.train.ct import training_grid

    cfg = _run(ae_run, discretisation="ict", time_sampling="lognormal", loss_weight="dsigma").train
    g = training_grid(S.Schedule(), 641, cfg)
    nsr = (g.sigma / g.alpha).double().numpy()
    z = (np.log(nsr) + 1.1) / 2.0
    below = float(g.probs.numpy()[nsr[1:] <= np.exp(-1.1)].sum())
    expected = (norm.cdf(0) - norm.cdf(z[0])) / (norm.cdf(z[-1]) - norm.cdf(z[0]))
    assert abs(below - expected) < 0.01
    assert abs(float(g.probs.sum()) - 1) < 1e-9
    assert abs(float(g.weight.double() @ g.probs) - 1) < 1e-5
    assert np.all(np.diff(g.weight.numpy()) < 0)


def test_ict_run_trains_and_resumes_on_the_grid_of_its_step(ae_run, tmp_path):
    """A curriculum run stopped mid-way resumes on the grid its step calls for (the log says which)."""
    import csv

    run = _run(ae_run, discretisation="ict", n_start=2, n_end=8, max_steps=12, time_sampling="lognormal",
               huber_norm="vector", huber_c=0.01, loss_weight="dsigma", target_network="student",
               curriculum_steps=12, log_every=1)
    train(build(CTRunConfig, to_dict_with(run, max_steps=6)), tmp_path / "r")
    train(run, tmp_path / "r")
    with open(tmp_path / "r" / "log.csv", newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if r["grid_points"]]
    # 12 steps over log2(8/2) + 1 = 3 stages: 4 steps each on 3, 5 and 9 points
    assert [int(r["grid_points"]) for r in rows] == [3] * 4 + [5] * 4 + [9] * 4
    assert load_checkpoint(tmp_path / "r" / "last.pt")["step"] == 12


def to_dict_with(run: CTRunConfig, **train: object) -> dict:
    from mlct.config import to_dict

    d = to_dict(run)
    d["train"] = d["train"] | train
    return d
