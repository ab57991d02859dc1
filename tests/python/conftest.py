"""Shared fixtures: the real Bandai clips kept under tests/fixtures/bvh, and small corpora."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
import torch

ROOT = Path(__file__).resolve().parents[2]
BVH_DIR = ROOT / "tests" / "fixtures" / "bvh"
os.environ.setdefault("HF_HUB_OFFLINE", "1")
torch.set_num_threads(1)


@pytest.fixture(scope="session")
def real_bvh_files() -> list[Path]:
    files = sorted(BVH_DIR.glob("*.bvh"))
    assert len(files) == 3
    return files


@pytest.fixture(scope="session")
def tiny_corpus(tmp_path_factory) -> Path:
    """A corpus built by `prepare` from the three real clips (with mirrors)."""
    from mlct.data.prepare import prepare

    out = tmp_path_factory.mktemp("corpus") / "hml"
    labels = out.parent / "labels.csv"
    rows = ["file,action,style"] + [
        f"{p.name},{p.stem.split('_')[1]},{p.stem.split('_')[2]}" for p in sorted(BVH_DIR.glob("*.bvh"))
    ]
    labels.write_text("\n".join(rows) + "\n")
    prepare(BVH_DIR, out, labels, seed=0, workers=1)
    # three clips all fall into train (the split deals 8 of every 10 to train); the tests that
    # need val/test reuse them, which is fine for mechanics and never done for real corpora
    for split in ("val", "test"):
        (out / f"{split}.txt").write_text((out / "train.txt").read_text())
    return out


def write_hml_fixture(root: Path, num_joints: int, feature_dim: int, n: int = 6, seed: int = 0) -> list[str]:
    """A HumanML3D-layout directory with random but well-formed files."""
    rng = np.random.default_rng(seed)
    for sub in ("new_joints", "new_joint_vecs", "texts"):
        (root / sub).mkdir(parents=True, exist_ok=True)
    ids = [f"{k:06d}" for k in range(n)]
    for k, mid in enumerate(ids):
        t = 40 + 10 * k
        np.save(
            root / "new_joint_vecs" / f"{mid}.npy", rng.standard_normal((t, feature_dim)).astype(np.float32)
        )
        np.save(
            root / "new_joints" / f"{mid}.npy", rng.standard_normal((t + 1, num_joints, 3)).astype(np.float32)
        )
        lines = [
            f"a person walks number {k}#a/DET person/NOUN walks/VERB#0.0#0.0",
            f"someone turns {k}#someone/PRON turns/VERB#0.0#0.0",
        ]
        if k == 0:
            lines.append("only the start#only/ADV the/DET start/NOUN#0.0#1.5")
        (root / "texts" / f"{mid}.txt").write_text("\n".join(lines) + "\n")
    np.save(root / "Mean.npy", np.zeros(feature_dim, np.float32))
    np.save(root / "Std.npy", np.ones(feature_dim, np.float32))
    (root / "train.txt").write_text("\n".join(ids[:4]) + "\n")
    (root / "val.txt").write_text(ids[4] + "\n")
    (root / "test.txt").write_text(ids[5] + "\nmissing_id\n")
    return ids


def interrupt_training_at(monkeypatch, module, step: int):
    """Make `module`'s training loop die right after its step-`step` checkpoint, as a kill would
    (its check_finite raises KeyboardInterrupt there); returns the function that undoes it."""
    real = module.check_finite

    def check(loss, at):
        if at == step:
            raise KeyboardInterrupt
        real(loss, at)

    monkeypatch.setattr(module, "check_finite", check)
    return lambda: monkeypatch.setattr(module, "check_finite", real)
