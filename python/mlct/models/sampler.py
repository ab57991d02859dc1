"""The VP schedule, the consistency parameterisation and Algorithm 2, in pure numpy.

No torch and no I/O: training imports the schedule from here, the ONNX pipeline runs the
sampler from here, and web/src/sampler.ts is a line-by-line port checked against
tests/vectors/. Equation numbers are the MLCT paper's.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field

import numpy as np


@dataclass(frozen=True)
class Schedule:
    """Constants of the VP schedule (eq. 10), the time grid and the skip scalings (eq. 11)."""

    beta0: float = 0.1
    beta1: float = 20.0
    eps: float = 0.002  # smallest time: the boundary where S(x, eps) = x
    T: float = 1.0
    N: int = 25  # grid points t_0 .. t_{N-1}
    rho: float = 7.0
    eta: float = 0.5  # sigma_data of the skip scalings (LCM's 0.5)
    time_scale: float = 10.0  # LCM's timestep_scaling: c_skip/c_out see 10 t
    grid: tuple[float, ...] = field(init=False)

    def __post_init__(self) -> None:
        i = np.arange(self.N, dtype=np.float64)
        a, b = self.eps ** (1 / self.rho), self.T ** (1 / self.rho)
        grid = (a + i / (self.N - 1) * (b - a)) ** self.rho  # Karras et al. spacing
        object.__setattr__(self, "grid", tuple(float(g) for g in grid))

    def to_dict(self) -> dict:
        d = asdict(self)
        d["grid"] = list(self.grid)
        return d


def alpha(s: Schedule, t: np.ndarray | float) -> np.ndarray:
    """alpha_t = exp(-t^2 (b1 - b0)/4 - t b0/2)."""
    t = np.asarray(t, dtype=np.float64)
    return np.exp(-(t**2) * (s.beta1 - s.beta0) / 4.0 - t * s.beta0 / 2.0)


def sigma(s: Schedule, t: np.ndarray | float) -> np.ndarray:
    """sigma_t = sqrt(1 - alpha_t^2) (the paper's eq. 10 misprints it)."""
    return np.sqrt(1.0 - alpha(s, t) ** 2)


def log_snr(s: Schedule, t: np.ndarray | float) -> np.ndarray:
    """lambda_t = log(alpha_t / sigma_t), the DPM-Solver time variable."""
    return np.log(alpha(s, t)) - np.log(sigma(s, t))


def c_skip(s: Schedule, t: np.ndarray | float) -> np.ndarray:
    """eq. 11 with time counted from eps: eta^2 / ((10 (t - eps))^2 + eta^2).

    The paper writes 10 t; counting from eps (as Song et al.'s consistency models do) makes
    the boundary condition S(x, eps) = x exact instead of approximate (c_skip(eps) = 0.9984)."""
    st = s.time_scale * (np.asarray(t, dtype=np.float64) - s.eps)
    return s.eta**2 / (st**2 + s.eta**2)


def c_out(s: Schedule, t: np.ndarray | float) -> np.ndarray:
    """eq. 11 with time counted from eps: 10 (t - eps) / sqrt((10 (t - eps))^2 + eta^2)."""
    st = s.time_scale * (np.asarray(t, dtype=np.float64) - s.eps)
    return st / np.sqrt(st**2 + s.eta**2)


def step_indices(s: Schedule, nfe: int, nfe_range: tuple[int, int] | None = None) -> list[int]:
    """Grid indices round(linspace(N-1, 0, nfe+1)); the model runs at the first `nfe` of them.
    nfe_range: what the caller's controls allow (manifest.controls.nfe, or the run's sampling
    config); without one, what the grid allows, [1, N-1]."""
    lo, hi = nfe_range or (1, s.N - 1)
    if not (isinstance(nfe, int | np.integer) and lo <= nfe <= hi):
        raise ValueError(f"nfe must be an integer in [{lo}, {hi}], got {nfe!r}")
    return [int(i) for i in np.round(np.linspace(s.N - 1, 0, nfe + 1))]


def dpm_solver_step(s: Schedule, x_t: np.ndarray, x0: np.ndarray, t: float, t_prev: float) -> np.ndarray:
    """One DPM-Solver++(1) step in data-prediction form from t to t_prev < t (eq. 12)."""
    h = log_snr(s, t_prev) - log_snr(s, t)
    return (sigma(s, t_prev) / sigma(s, t)) * x_t - alpha(s, t_prev) * np.expm1(-h) * x0


DenoiseFn = Callable[[np.ndarray, float], np.ndarray]


@dataclass
class SampleTrace:
    """Everything one run of Algorithm 2 computed, for test vectors and timing."""

    indices: list[int]
    times: list[float]
    model_inputs: list[np.ndarray]
    model_outputs: list[np.ndarray]

    @property
    def latent(self) -> np.ndarray:
        return self.model_outputs[-1]


def sample(
    s: Schedule, denoise: DenoiseFn, noise: np.ndarray, nfe: int, nfe_range: tuple[int, int] | None = None
) -> SampleTrace:
    """Algorithm 2: multistep consistency sampling.

    denoise(x, t) -> clamped S(x, t, c) with the condition already bound.
    noise: (nfe, *latent_shape) standard normal draws; noise[0] is x_T and noise[k] re-noises
    before step k. nfe_range: as for step_indices. Returns the trace; the sample is trace.latent.
    """
    indices = step_indices(s, nfe, nfe_range)[:-1]
    if noise.shape[0] < nfe:
        raise ValueError(f"need {nfe} noise draws, got {noise.shape[0]}")
    trace = SampleTrace(indices=indices, times=[], model_inputs=[], model_outputs=[])
    x = noise[0].astype(np.float64)
    z0 = x
    for k, idx in enumerate(indices):
        t = s.grid[idx]
        if k > 0:  # re-noise the previous estimate to the next, lower time
            x = alpha(s, t) * z0 + sigma(s, t) * noise[k]
        z0 = np.clip(np.asarray(denoise(x.astype(np.float32), t), dtype=np.float64), -1.0, 1.0)
        trace.times.append(t)
        trace.model_inputs.append(x)
        trace.model_outputs.append(z0)
    return trace


DDIM_STEPS = (1, 1000)  # the latent-diffusion baseline's step range


def ddim_times(s: Schedule, steps: int) -> np.ndarray:
    """steps+1 times from T down to eps, uniform in t (MLD's DDIM uses uniform timesteps)."""
    lo, hi = DDIM_STEPS
    if not (isinstance(steps, int | np.integer) and lo <= steps <= hi):
        raise ValueError(f"DDIM steps must be an integer in [{lo}, {hi}], got {steps!r}")
    return np.linspace(s.T, s.eps, steps + 1)


def ddim_sample(s: Schedule, eps_fn: DenoiseFn, noise: np.ndarray, steps: int) -> SampleTrace:
    """Deterministic DDIM (eta = 0) for the latent-diffusion baseline; eps_fn(x, t) returns the
    guided noise prediction. noise[0] is x_T. One model call per step (the caller may batch
    conditional and unconditional inside eps_fn)."""
    times = ddim_times(s, steps)
    x = noise[0].astype(np.float64)
    trace = SampleTrace(indices=list(range(steps)), times=[], model_inputs=[], model_outputs=[])
    for t, t_next in zip(times[:-1], times[1:], strict=True):
        eps = np.asarray(eps_fn(x.astype(np.float32), float(t)), dtype=np.float64)
        x0 = np.clip((x - sigma(s, t) * eps) / alpha(s, t), -1.0, 1.0)
        trace.times.append(float(t))
        trace.model_inputs.append(x)
        x = alpha(s, t_next) * x0 + sigma(s, t_next) * eps
        trace.model_outputs.append(x0)
    return trace
