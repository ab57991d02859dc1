from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import torch
from conftest import interrupt_training_at

from mlct.config import build, to_dict
from mlct.data.corpus import load_split, load_stats
from mlct.data.features import features_to_joints as f2j_numpy
from mlct.models.autoencoder import AutoencoderConfig, MotionAutoencoder, quantize
from mlct.models.motion_ops import features_to_joints as f2j_torch
from mlct.models.reconstruction import evaluate
from mlct.models.runs import AERunConfig, load_checkpoint
from mlct.train.ae import train

TINY = {
    "feature_dim": 263,
    "max_frames": 196,
    "latent_tokens": 2,
    "latent_dim": 16,
    "width": 32,
    "layers": 1,
    "heads": 2,
    "ff": 64,
    "dropout": 0.0,
    "downsample": 4,
    "levels": 256,
}


@pytest.mark.parametrize("levels", [4, 64, 256])
def test_quantizer_lies_on_the_grid_with_identity_gradient(levels):
    x = torch.linspace(-4, 4, 1001, requires_grad=True)
    z = quantize(x, levels)
    assert z.abs().max() <= 1.0
    grid = z.detach() * levels
    np.testing.assert_allclose(grid, grid.round(), atol=1e-4)  # on the 2l+1 points k/l
    assert len(torch.unique(grid.round())) <= 2 * levels + 1
    # straight-through: dz/dx is d tanh/dx, i.e. the round counts as identity
    y = torch.tanh(x)
    y.retain_grad()
    zq = y + (torch.round(y * levels) / levels - y).detach()
    zq.sum().backward()
    np.testing.assert_allclose(y.grad, np.ones(1001))
    x2 = x.detach().clone().requires_grad_(True)
    quantize(x2, levels).sum().backward()
    np.testing.assert_allclose(x2.grad, 1 - torch.tanh(x2.detach()) ** 2, rtol=1e-4, atol=1e-7)


@pytest.mark.parametrize(
    "kind, queries", [("quantized", "learned"), ("kl", "learned"), ("quantized", "sinusoid")]
)
def test_shapes_for_several_lengths(kind, queries):
    m = MotionAutoencoder(AutoencoderConfig(**TINY | {"kind": kind, "decoder_queries": queries})).eval()
    for t in (20, 57, 196):
        x = torch.randn(3, t, 263)
        mask = torch.zeros(3, t, dtype=torch.bool)
        mask[0, :t], mask[1, : t // 2], mask[2, :20] = True, True, True
        z, _ = m.encode(x, mask)
        assert z.shape == (3, 2, 16)
        out = m.decode(z, mask.sum(1), t)
        assert out.shape[0] == 3 and out.shape[1] >= t and out.shape[2] == 263
        assert m.decode(z, mask.sum(1)).shape[1] == 196
        if kind == "quantized":
            assert z.abs().max() <= 1


def test_sinusoid_decoder_queries_start_from_the_encoders_positions():
    from mlct.models.autoencoder import sinusoid

    cfg = AutoencoderConfig(**TINY | {"decoder_queries": "sinusoid"})
    dec = MotionAutoencoder(cfg).decoder
    torch.testing.assert_close(dec.query_pos, sinusoid(196 // 4, 32))
    assert "query_pos" not in dec.state_dict()  # rebuilt from the config, never stored
    learned = MotionAutoencoder(AutoencoderConfig(**TINY)).decoder
    assert set(learned.state_dict()) == set(dec.state_dict())  # same parameters either way
    with pytest.raises(ValueError, match="decoder_queries must be"):
        AutoencoderConfig(**TINY | {"decoder_queries": "fourier"})


def test_padding_does_not_change_the_latent():
    m = MotionAutoencoder(AutoencoderConfig(**TINY | {"downsample": 1})).eval()
    x = torch.randn(1, 40, 263)
    z1, _ = m.encode(x, torch.ones(1, 40, dtype=torch.bool))
    xp = torch.cat([x, torch.randn(1, 24, 263)], 1)
    mask = torch.zeros(1, 64, dtype=torch.bool)
    mask[:, :40] = True
    z2, _ = m.encode(xp, mask)
    torch.testing.assert_close(z1, z2, atol=1e-5, rtol=0)


def test_torch_and_numpy_feature_to_joint_transforms_agree(tiny_corpus):
    f = np.load(next((tiny_corpus / "new_joint_vecs").glob("*.npy")))
    np.testing.assert_allclose(f2j_torch(torch.from_numpy(f)[None])[0].numpy(), f2j_numpy(f), atol=1e-5)


def _run_config(corpus, out_steps: int, **train) -> AERunConfig:
    return build(
        AERunConfig,
        {
            "name": "t",
            "data": str(corpus),
            "model": TINY,
            "train": {
                "batch_size": 4,
                "lr": 3e-3,
                "warmup_steps": 5,
                "max_steps": out_steps,
                "eval_every": 10**6,
                "ckpt_every": 10,
                "log_every": 5,
                "threads": 1,
            }
            | train,
        },
    )


def test_overfit_a_handful_of_clips(tiny_corpus, tmp_path):
    run = build(
        AERunConfig,
        {
            "name": "overfit",
            "data": str(tiny_corpus),
            "model": TINY | {"latent_tokens": 4, "latent_dim": 32, "width": 64, "layers": 2, "ff": 256},
            "train": {
                "batch_size": 6,
                "lr": 1e-3,
                "warmup_steps": 10,
                "max_steps": 400,
                "eval_every": 400,
                "ckpt_every": 400,
                "log_every": 50,
                "threads": 1,
            },
        },
    )
    train(run, tmp_path / "run")
    ck = load_checkpoint(tmp_path / "run" / "best.pt")
    m = MotionAutoencoder(run.model)
    m.load_state_dict(ck["model"])
    mean, std = load_stats(tiny_corpus)
    ev = evaluate(m, load_split(tiny_corpus, "train"), mean, std)
    assert ev["feature_l1"] < 0.3 and ev["mpjpe_mm"] < 35, ev  # from ~0.8 and ~150 mm at initialisation
    assert (tmp_path / "run" / "loss.png").exists() and (tmp_path / "run" / "log.csv").exists()


def test_resume_continues_at_the_saved_step_with_the_same_optimizer(tiny_corpus, tmp_path, monkeypatch):
    import mlct.train.ae as T

    out = tmp_path / "run"
    undo = interrupt_training_at(monkeypatch, T, 20)
    with pytest.raises(KeyboardInterrupt):
        train(_run_config(tiny_corpus, 30), out)
    undo()
    assert load_checkpoint(out / "last.pt")["step"] == 20
    train(_run_config(tiny_corpus, 30), out)
    resumed = load_checkpoint(out / "last.pt")
    train(_run_config(tiny_corpus, 30), tmp_path / "straight")
    straight = load_checkpoint(tmp_path / "straight" / "last.pt")
    assert resumed["step"] == straight["step"] == 30
    for k in straight["model"]:
        torch.testing.assert_close(resumed["model"][k], straight["model"][k], atol=1e-6, rtol=1e-5)
    for k, st in straight["optimizer"]["state"].items():
        torch.testing.assert_close(
            resumed["optimizer"]["state"][k]["exp_avg"], st["exp_avg"], atol=1e-7, rtol=1e-5
        )
        assert resumed["optimizer"]["state"][k]["step"] == st["step"] == 30


def test_kill_9_resumes_from_the_last_checkpoint(tiny_corpus, tmp_path):
    """`mlct train-ae` killed with SIGKILL mid-run; the same command continues from last.pt."""
    import yaml

    cfg = tmp_path / "tiny.yaml"
    run = _run_config(tiny_corpus, 100000)
    cfg.write_text(yaml.safe_dump(json.loads(json.dumps(__import__("dataclasses").asdict(run)))))
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "mlct.cli", "train-ae", "--config", str(cfg), "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 180
    while time.time() < deadline and not (out / "last.pt").exists():
        time.sleep(0.2)
    time.sleep(1.0)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    saved = load_checkpoint(out / "last.pt")["step"]
    assert saved >= 10 and saved % 10 == 0
    res = subprocess.run(
        cmd + ["--set", f"train.max_steps={saved + 10}"], capture_output=True, text=True, timeout=300
    )
    assert res.returncode == 0, res.stderr[-2000:]
    assert f"resuming from {out / 'last.pt'} at step {saved}" in res.stdout
    assert load_checkpoint(out / "last.pt")["step"] == saved + 10


def test_nan_loss_stops_with_the_step_number(tiny_corpus, tmp_path, capsys):
    run = _run_config(tiny_corpus, 50, lr=1e30)
    with pytest.raises(SystemExit) as e:
        train(run, tmp_path / "nan")
    assert e.value.code == 3
    assert "loss became" in capsys.readouterr().out


def test_one_process_gloo_ddp_run(tiny_corpus, tmp_path):
    res = train(_run_config(tiny_corpus, 5, ddp=True), tmp_path / "ddp")
    assert res["step"] == 5


def test_resume_accepts_a_config_key_added_later_at_its_default(tmp_path):
    from mlct.config import to_dict
    from mlct.train.loop import load_resume_checkpoint, save_checkpoint

    run = build(AERunConfig, {"name": "t"})
    old = to_dict(run)
    del old["train"]["kl_weight"]  # as if written before the key existed
    save_checkpoint(tmp_path / "last.pt", {"config": old, "step": 7})

    def normalise(c: dict) -> dict:
        return to_dict(build(AERunConfig, c))

    assert load_resume_checkpoint(tmp_path / "last.pt", to_dict(run), normalise)["step"] == 7
    with pytest.raises(ValueError, match="different config"):
        load_resume_checkpoint(tmp_path / "last.pt", to_dict(run))  # without it, the key differs
    changed = to_dict(build(AERunConfig, {"name": "t", "train": {"kl_weight": 0.5}}))
    with pytest.raises(ValueError, match="different config"):
        load_resume_checkpoint(tmp_path / "last.pt", changed, normalise)
    # the budget and the thread count may change (a run continued on more cores)
    faster = to_dict(build(AERunConfig, {"name": "t", "train": {"threads": 8, "max_minutes": 90}}))
    assert load_resume_checkpoint(tmp_path / "last.pt", faster, normalise)["step"] == 7


def test_weighted_batcher_draws_by_the_weights_and_resumes_the_same_batches():
    from mlct.train.ae import Batcher

    w = np.array([0.7, 0.1, 0.1, 0.1])
    b = Batcher(4, 2, seed=3, weights=w, lengths=[10, 20, 30, 40])
    draws = np.concatenate([b.next() for _ in range(2000)])
    share = np.bincount(draws, minlength=4) / len(draws)
    np.testing.assert_allclose(share, w, atol=0.02)
    st = b.state()
    ahead = [b.next().tolist() for _ in range(5)]
    b2 = Batcher(4, 2, seed=3, weights=w, lengths=[10, 20, 30, 40])
    b2.load(st)
    assert [b2.next().tolist() for _ in range(5)] == ahead


def test_root_position_and_velocity_weights_select_their_feature_dims():
    from mlct.models.runs import AETrainConfig
    from mlct.train.ae import reconstruction_loss

    m = MotionAutoencoder(AutoencoderConfig(**TINY)).eval()
    x, mask = torch.zeros(1, 20, 263), torch.ones(1, 20, dtype=torch.bool)
    mean, std = torch.zeros(263), torch.ones(263)
    with torch.no_grad():
        recon = m(x, mask)[0]
    per_dim = torch.nn.functional.smooth_l1_loss(recon, x, reduction="none").mean((0, 1))
    for root, pos, vel in [(1.0, 1.0, 1.0), (20.0, 1.0, 1.0), (1.0, 4.0, 1.0), (1.0, 1.0, 8.0)]:
        w = torch.ones(263)
        # HumanML3D: 4 root, 63 positions, 126 rotations, 66 velocities (193:259), 4 contacts
        w[:4], w[4:67], w[193:259] = root, pos, vel
        cfg = AETrainConfig(root_weight=root, position_weight=pos, velocity_weight=vel)
        _, parts = reconstruction_loss(m, x, mask, mean, std, cfg)
        assert parts["feature"] == pytest.approx(float((per_dim * w).sum() / w.sum()), rel=1e-5)
    with pytest.raises(ValueError, match="balance must lie in"):
        AETrainConfig(balance=2.0)
    with pytest.raises(ValueError, match="velocity_weight must be positive"):
        AETrainConfig(velocity_weight=0.0)


def test_warm_start_takes_the_weights_with_a_fresh_optimizer(tiny_corpus, tmp_path, capsys):
    train(_run_config(tiny_corpus, 20), tmp_path / "base")
    base = load_checkpoint(tmp_path / "base" / "best.pt")
    warm = _run_config(tiny_corpus, 0, init_from=str(tmp_path / "base"), velocity_weight=8.0, max_steps=1)
    # max_steps 1 with lr 0: the weights after the first step are the warm start's
    warm = build(AERunConfig, to_dict(warm) | {"train": to_dict(warm)["train"] | {"lr": 0.0}})
    train(warm, tmp_path / "warm")
    assert "warm start from" in capsys.readouterr().out
    ck = load_checkpoint(tmp_path / "warm" / "last.pt")
    assert ck["step"] == 1 and all(s["step"] == 1 for s in ck["optimizer"]["state"].values())
    for k, v in base["model"].items():
        torch.testing.assert_close(ck["model"][k], v)
    # a resumed warm run continues from its own last.pt, not from the warm start again
    resumed = build(AERunConfig, to_dict(warm) | {"train": to_dict(warm)["train"] | {"max_steps": 2}})
    train(resumed, tmp_path / "warm")
    assert "resuming from" in capsys.readouterr().out
    with pytest.raises(FileNotFoundError, match="name a stage-1 run folder"):
        train(_run_config(tiny_corpus, 1, init_from=str(tmp_path / "nothing")), tmp_path / "bad")
    other = build(AERunConfig, to_dict(warm) | {"model": TINY | {"latent_dim": TINY["latent_dim"] * 2}})
    with pytest.raises(ValueError, match="do not fit this run's model config"):
        train(other, tmp_path / "bad2")


def test_balanced_training_by_action_uses_the_corpus_labels(tiny_corpus, tmp_path, capsys):
    res = train(_run_config(tiny_corpus, 4, balance=0.5), tmp_path / "bal")
    assert res["step"] == 4
    assert "balanced sampling by action (power 0.5)" in capsys.readouterr().out
    bad = tmp_path / "nolabels"
    shutil.copytree(tiny_corpus, bad)
    (bad / "labels.json").unlink()
    run = build(AERunConfig, to_dict(_run_config(tiny_corpus, 4, balance=0.5)) | {"data": str(bad)})
    with pytest.raises(FileNotFoundError, match="set train.balance: 0"):
        train(run, tmp_path / "bal2")


def test_temporal_std_counts_only_the_valid_frames():
    from mlct.models.reconstruction import _temporal_std

    v = torch.tensor([[[0.0], [2.0], [100.0]], [[5.0], [5.0], [5.0]]])
    m = torch.tensor([[1.0, 1.0, 0.0], [1.0, 1.0, 1.0]])
    torch.testing.assert_close(_temporal_std(v, m), torch.tensor([1.0, 0.0]))


def test_oversampling_says_what_it_matched_and_refuses_bad_shares(tiny_corpus, tmp_path, capsys):
    cfg = _run_config(tiny_corpus, 2, oversample=("action=wave-*",), oversample_share=0.5)
    assert train(cfg, tmp_path / "o")["step"] == 2
    out = capsys.readouterr().out
    assert "2 motions match ['action=wave-*']; they get 50% of the draws (were 33.3%)" in out
    with pytest.raises(ValueError, match=r"oversample_share must lie in \(0, 1\)"):
        _run_config(tiny_corpus, 2, oversample=("action=wave-*",), oversample_share=1.0)


def test_a_grown_decoder_decodes_as_the_old_one_until_it_trains():
    from mlct.models.autoencoder import load_growing_decoder

    torch.manual_seed(0)
    old = MotionAutoencoder(AutoencoderConfig(**TINY)).eval()
    new = MotionAutoencoder(AutoencoderConfig(**TINY | {"decoder_layers": TINY["layers"] + 2})).eval()
    grown = load_growing_decoder(new, old.state_dict())
    assert grown == [TINY["layers"], TINY["layers"] + 1]
    z = torch.rand(3, TINY["latent_tokens"], TINY["latent_dim"]) * 2 - 1
    lengths = torch.tensor([40, 80, 196])
    with torch.no_grad():
        torch.testing.assert_close(new.decode(z, lengths), old.decode(z, lengths), atol=1e-6, rtol=1e-5)
    with pytest.raises(RuntimeError, match="does not fit"):
        load_growing_decoder(old, new.state_dict())  # shrinking is not growing
    with pytest.raises(ValueError, match="decoder_layers must be >= 0"):
        AutoencoderConfig(**TINY | {"decoder_layers": -1})


def test_a_frozen_encoder_keeps_the_warm_starts_latents(tiny_corpus, tmp_path, capsys):
    from mlct.models.reconstruction import collate
    from mlct.models.runs import load_autoencoder

    train(_run_config(tiny_corpus, 10), tmp_path / "base")
    cfg = build(
        AERunConfig,
        to_dict(_run_config(tiny_corpus, 10, init_from=str(tmp_path / "base"), freeze_encoder=True))
        | {"model": TINY | {"decoder_layers": TINY["layers"] + 1}},
    )
    train(cfg, tmp_path / "grown")
    assert "decoder grown by 1 layers" in capsys.readouterr().out
    base, _ = load_autoencoder(tmp_path / "base", "last")
    grown, _ = load_autoencoder(tmp_path / "grown", "last")
    recs = load_split(tiny_corpus, "train")
    mean, std = load_stats(tiny_corpus)
    x, mask = collate(recs, np.arange(len(recs)), mean, std, TINY["downsample"])
    with torch.no_grad():
        torch.testing.assert_close(grown.encode(x, mask)[0], base.encode(x, mask)[0], rtol=0, atol=0)
        assert not torch.allclose(grown.decode(*_z_and_lengths(grown, x, mask)),
                                  base.decode(*_z_and_lengths(base, x, mask)))  # the decoder trained


def _z_and_lengths(model, x, mask):
    return model.encode(x, mask)[0], mask.sum(1)


def test_a_frozen_decoder_stays_bit_for_bit_while_the_encoder_fits_it(tiny_corpus, tmp_path):
    from mlct.models.reconstruction import collate
    from mlct.models.runs import load_autoencoder

    train(_run_config(tiny_corpus, 10), tmp_path / "base")
    train(_run_config(tiny_corpus, 10, init_from=str(tmp_path / "base"), freeze_decoder=True),
          tmp_path / "refit")
    base, _ = load_autoencoder(tmp_path / "base", "last")
    refit, _ = load_autoencoder(tmp_path / "refit", "last")
    theirs = refit.decoder.state_dict()
    for name, a in base.decoder.state_dict().items():
        assert torch.equal(a, theirs[name]), name
    recs = load_split(tiny_corpus, "train")
    mean, std = load_stats(tiny_corpus)
    x, mask = collate(recs, np.arange(len(recs)), mean, std, TINY["downsample"])
    with torch.no_grad():
        assert not torch.equal(refit.encode(x, mask)[0], base.encode(x, mask)[0])  # the encoder trained
    with pytest.raises(ValueError, match="leave nothing to train"):
        _run_config(tiny_corpus, 10, freeze_encoder=True, freeze_decoder=True)
