from __future__ import annotations

import math

import numpy as np
import pytest

from mlct.inference.noise import Mulberry32, gaussians, generation_noise
from mlct.models import sampler as S

SCHED = S.Schedule()


def test_schedule_against_hand_computed_values():
    # alpha(1) = exp(-(20 - 0.1)/4 - 0.1/2) = exp(-5.025)
    assert S.alpha(SCHED, 1.0) == pytest.approx(math.exp(-5.025), rel=1e-12)
    assert S.sigma(SCHED, 1.0) == pytest.approx(math.sqrt(1 - math.exp(-10.05)), rel=1e-12)
    a = math.exp(-(0.5**2) * 19.9 / 4 - 0.05 / 2)
    assert S.alpha(SCHED, 0.5) == pytest.approx(a, rel=1e-12)
    assert S.log_snr(SCHED, 0.5) == pytest.approx(math.log(a / math.sqrt(1 - a * a)), rel=1e-12)
    # Karras grid, rho = 7, 25 points from 0.002 to 1
    assert (
        len(SCHED.grid) == 25
        and SCHED.grid[0] == pytest.approx(0.002)
        and SCHED.grid[-1] == pytest.approx(1.0)
    )
    mid = (0.002 ** (1 / 7) + 12 / 24 * (1 - 0.002 ** (1 / 7))) ** 7
    assert SCHED.grid[12] == pytest.approx(mid, rel=1e-12)
    assert all(b > a for a, b in zip(SCHED.grid, SCHED.grid[1:], strict=False))


def test_skip_scalings():
    # at t = 0.502: 10 (t - eps) = 5, eta = 0.5 -> c_skip = 0.25 / 25.25, c_out = 5 / sqrt(25.25)
    assert S.c_skip(SCHED, 0.502) == pytest.approx(0.25 / 25.25, rel=1e-12)
    assert S.c_out(SCHED, 0.502) == pytest.approx(5 / math.sqrt(25.25), rel=1e-12)
    # boundary condition: S(x, eps) = x exactly
    assert S.c_skip(SCHED, SCHED.eps) == 1.0 and S.c_out(SCHED, SCHED.eps) == 0.0


def test_dpm_solver_step_is_exact_for_the_true_x0():
    rng = np.random.default_rng(0)
    x0, z = rng.uniform(-1, 1, (4, 8)), rng.standard_normal((4, 8))
    t, s = SCHED.grid[20], SCHED.grid[19]
    x_t = S.alpha(SCHED, t) * x0 + S.sigma(SCHED, t) * z
    x_s = S.dpm_solver_step(SCHED, x_t, x0, t, s)
    np.testing.assert_allclose(x_s, S.alpha(SCHED, s) * x0 + S.sigma(SCHED, s) * z, atol=1e-12)


def test_step_indices_and_range():
    assert S.step_indices(SCHED, 1) == [24, 0]
    assert S.step_indices(SCHED, 2) == [24, 12, 0]
    assert S.step_indices(SCHED, 4) == [24, 18, 12, 6, 0]
    assert S.step_indices(SCHED, 8) == [24, 21, 18, 15, 12, 9, 6, 3, 0]
    for bad in (0, 9, 2.5, "2"):
        with pytest.raises(ValueError, match=r"nfe must be an integer in \[1, 8\]"):
            S.step_indices(SCHED, bad, (1, 8))
    assert len(S.step_indices(SCHED, 24)) == 25  # without the controls' range, the grid's
    with pytest.raises(ValueError, match=r"^nfe must be an integer in \[1, 24\], got 25$"):
        S.step_indices(SCHED, 25)


def test_the_sampler_refuses_an_nfe_outside_the_callers_range():
    noise = np.zeros((3, 4, 8))
    with pytest.raises(ValueError, match=r"^nfe must be an integer in \[1, 2\], got 3$"):
        S.sample(SCHED, lambda x, t: x, noise, 3, (1, 2))
    assert len(S.sample(SCHED, lambda x, t: x, noise, 3).times) == 3


def test_nfe1_is_one_clamped_evaluation():
    noise = np.random.default_rng(1).standard_normal((1, 4, 8))
    calls = []

    def model(x, t):
        calls.append((x.copy(), t))
        return 3 * x  # out of range: the sampler must clamp

    tr = S.sample(SCHED, model, noise, 1)
    assert len(calls) == 1 and calls[0][1] == SCHED.grid[24]
    np.testing.assert_allclose(tr.latent, np.clip(3 * noise[0].astype(np.float32), -1, 1), atol=1e-7)


def test_multistep_renoises_with_the_given_noise():
    noise = np.random.default_rng(2).standard_normal((2, 3, 5))
    tr = S.sample(SCHED, lambda x, t: np.full_like(x, 0.5), noise, 2)
    t1 = SCHED.grid[12]
    np.testing.assert_allclose(tr.model_inputs[1], S.alpha(SCHED, t1) * 0.5 + S.sigma(SCHED, t1) * noise[1])
    assert tr.times == [SCHED.grid[24], SCHED.grid[12]]


def test_ddim_recovers_x0_with_an_oracle():
    x0 = np.random.default_rng(3).uniform(-0.9, 0.9, (2, 4))
    noise = np.random.default_rng(4).standard_normal((1, 2, 4))
    state = {}

    def eps(x, t):  # the exact noise given the true x0
        return (x - S.alpha(SCHED, t) * x0) / S.sigma(SCHED, t)

    tr = S.ddim_sample(SCHED, eps, noise, 10)
    np.testing.assert_allclose(tr.latent, x0, atol=1e-5)
    assert not state


def test_noise_generator_is_deterministic_and_gaussian():
    assert Mulberry32(0).next_uint32() == Mulberry32(0).next_uint32()
    a = gaussians(123, 20000)
    assert abs(a.mean()) < 0.03 and abs(a.std() - 1) < 0.03
    np.testing.assert_array_equal(gaussians(5, 7), gaussians(5, 8)[:7])
    g = generation_noise(9, 3, (2, 4))
    np.testing.assert_array_equal(g.ravel(), gaussians(9, 24))
    with pytest.raises(ValueError, match="seed must be an integer"):
        Mulberry32(-1)


def test_mulberry32_reference_values():
    # first outputs of mulberry32(1) computed by the JavaScript reference implementation
    rng = Mulberry32(1)
    assert [rng.next_uint32() for _ in range(3)] == [2693262067, 11749833, 2265367787]
