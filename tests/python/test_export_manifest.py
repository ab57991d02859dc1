"""The manifest's controls are the run config's: the export is their only writer."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import pytest

from mlct.config import build
from mlct.models.runs import CTRunConfig, SamplingConfig
from mlct_export.manifest import _controls

SHIPPED = json.loads((Path(__file__).resolve().parents[2] / "public/models/manifest.json").read_text())


def test_the_controls_come_from_the_run_config():
    run = build(
        CTRunConfig,
        {
            "sampling": {"nfe_max": 4, "nfe": 3, "seconds": 2.5},
            "train": {"omega": 2.0, "omega_min": 1.0, "omega_max": 3.0},
        },
    )
    controls = _controls(SimpleNamespace(run=run))
    assert controls["nfe"] == {"min": 1, "max": 4, "default": 3}
    assert controls["omega"] == {"min": 1.0, "max": 3.0, "default": 2.0, "step": 0.5}
    assert controls["seconds"]["default"] == 2.5


def test_the_shipped_controls_are_the_default_run_configs():
    assert _controls(SimpleNamespace(run=CTRunConfig())) == SHIPPED["controls"]


def test_a_sampling_config_out_of_order_is_refused():
    with pytest.raises(ValueError, match=r"^sampling: need 1 <= nfe_min <= nfe <= nfe_max, got 1, 9, 8$"):
        SamplingConfig(nfe=9)
