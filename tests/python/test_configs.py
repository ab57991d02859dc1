"""Every shipped configuration builds through its stage's dataclass, and the recipes whose runs
are quoted in bench/ stay what those runs were trained with."""

from __future__ import annotations

from pathlib import Path

import pytest

from mlct.config import CONFIG_DIR, load_config
from mlct.train_ae import AERunConfig
from mlct.train_ct import CTRunConfig

CONFIGS = sorted(Path(CONFIG_DIR).glob("*.yaml"))


@pytest.mark.parametrize("path", CONFIGS, ids=[p.stem for p in CONFIGS])
def test_every_config_builds(path):
    cls = AERunConfig if path.stem.startswith("ae_") else CTRunConfig
    run = load_config(cls, path)
    assert run.name


def test_the_cpu_autoencoder_recipes():
    v2 = load_config(AERunConfig, "ae_cpu_v2").train
    assert (v2.root_weight, v2.position_weight, v2.balance, v2.max_steps) == (1.0, 1.0, 0.0, 11000)
    assert load_config(AERunConfig, "ae_cpu_l64").train.position_weight == 1.0  # ablations on v2
    cpu = load_config(AERunConfig, "ae_cpu").train
    assert (cpu.root_weight, cpu.position_weight, cpu.balance, cpu.balance_by) == (20.0, 16.0, 0.5, "action")
