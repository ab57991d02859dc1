"""A run folder's config as inference reads it, and the denoiser's scalings from the one schedule."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from mlct.models import sampler as S
from mlct.models.denoiser import DenoiserConfig, LatentDenoiser
from mlct.models.runs import read_ct_run


def test_older_runs_copies_of_the_schedule_are_dropped():
    run = read_ct_run(
        {"name": "old", "model": {"latent_dim": 128, "eta": 0.5, "time_scale": 10.0, "eps": 0.002}}
    )
    assert run.model.latent_dim == 128 and not hasattr(run.model, "eta")


def test_a_copy_that_differs_from_the_schedule_is_refused():
    with pytest.raises(ValueError, match=r"^model.eta differs from the sampler's schedule \(0.5\); "):
        read_ct_run({"name": "old", "model": {"eta": 0.3}})


def test_the_denoisers_scalings_are_the_samplers():
    schedule = S.Schedule()
    model = LatentDenoiser(
        DenoiserConfig(latent_tokens=2, latent_dim=8, width=32, layers=1, heads=2, ff=64), schedule
    )
    t = np.array(schedule.grid)
    c_skip, c_out = model.scalings(torch.tensor(t, dtype=torch.float64))
    np.testing.assert_allclose(c_skip.squeeze().numpy(), S.c_skip(schedule, t), rtol=1e-12)
    np.testing.assert_allclose(c_out.squeeze().numpy(), S.c_out(schedule, t), rtol=1e-12, atol=1e-15)
