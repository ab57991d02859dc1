"""The latent denoiser S(x_t, t, c, omega, I) of MLCT stage 2 (and of the diffusion baseline).

A pre-norm transformer over [time token, text token, guidance-scale token, n latent tokens].
Clustering guidance: the reference latent I (n x d) enters every block through its own
linear layer, added to the latent tokens (authors' fusion; the linears start at zero so the
network begins as if unguided). Consistency parameterisation (eq. 11):
S = c_skip(t) x_t + c_out(t) F(x_t, t, c); the diffusion baseline returns F as noise prediction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import nn

from mlct.models.sampler import Schedule


@dataclass(frozen=True)
class DenoiserConfig:
    # The latent's shape has one home, the stage-1 model (AutoencoderConfig): `mlct train-ct` sets
    # these two from the latents it trains on, and a trained run carries them in its checkpoint;
    # a stage-2 config never types them.
    latent_tokens: int = 0
    latent_dim: int = 0
    text_dim: int = 384
    width: int = 256
    layers: int = 6
    heads: int = 4
    ff: int = 1024
    dropout: float = 0.0
    omega_input: bool = True  # guidance scale as an input token (False: fixed-omega model)
    omega_max: float = 8.0  # for the embedding's scale
    cluster_guidance: bool = True
    parameterization: str = "consistency"  # "consistency" | "eps" (diffusion baseline)

    def __post_init__(self) -> None:
        if self.parameterization not in ("consistency", "eps"):
            raise ValueError(
                f"parameterization must be 'consistency' or 'eps', got {self.parameterization!r}"
            )


def timestep_embedding(x: torch.Tensor, dim: int, max_period: float = 10000.0) -> torch.Tensor:
    """Sinusoidal embedding of a (B,) float tensor (already scaled to ~[0, 1000])."""
    half = dim // 2
    freqs = torch.exp(-math.log(max_period) * torch.arange(half, dtype=torch.float32, device=x.device) / half)
    args = x[:, None].float() * freqs[None]
    return torch.cat([torch.cos(args), torch.sin(args)], dim=-1)


class Block(nn.Module):
    def __init__(self, cfg: DenoiserConfig):
        super().__init__()
        self.norm1 = nn.LayerNorm(cfg.width)
        self.attn = nn.MultiheadAttention(cfg.width, cfg.heads, dropout=cfg.dropout, batch_first=True)
        self.norm2 = nn.LayerNorm(cfg.width)
        self.mlp = nn.Sequential(nn.Linear(cfg.width, cfg.ff), nn.GELU(), nn.Linear(cfg.ff, cfg.width))

    def forward(self, h: torch.Tensor) -> torch.Tensor:
        a = self.norm1(h)
        h = h + self.attn(a, a, a, need_weights=False)[0]
        return h + self.mlp(self.norm2(h))


class LatentDenoiser(nn.Module):
    """The skip scalings read `schedule` (eta, time_scale, eps), the one the sampler runs."""

    def __init__(self, cfg: DenoiserConfig, schedule: Schedule):
        super().__init__()
        if cfg.latent_tokens < 1 or cfg.latent_dim < 1:
            raise ValueError(
                f"the denoiser's latent shape is {cfg.latent_tokens}x{cfg.latent_dim}: it comes from the "
                "stage-1 latents (train-ct sets it) or from a trained run's checkpoint"
            )
        self.cfg = cfg
        self.schedule = schedule
        w = cfg.width
        self.time_mlp = nn.Sequential(nn.Linear(w, w), nn.SiLU(), nn.Linear(w, w))
        self.text_mlp = nn.Sequential(nn.Linear(cfg.text_dim, w), nn.SiLU(), nn.Linear(w, w))
        self.omega_mlp = (
            nn.Sequential(nn.Linear(w, w), nn.SiLU(), nn.Linear(w, w)) if cfg.omega_input else None
        )
        self.latent_in = nn.Linear(cfg.latent_dim, w)
        n_cond = 3 if cfg.omega_input else 2
        self.pos = nn.Parameter(torch.randn(n_cond + cfg.latent_tokens, w) * 0.02)
        self.blocks = nn.ModuleList(Block(cfg) for _ in range(cfg.layers))
        if cfg.cluster_guidance:
            self.ref_proj = nn.ModuleList(nn.Linear(cfg.latent_dim, w) for _ in range(cfg.layers))
            for lin in self.ref_proj:  # start unguided: the fusion is learned from zero
                nn.init.zeros_(lin.weight)
                nn.init.zeros_(lin.bias)
        self.norm = nn.LayerNorm(w)
        self.out = nn.Linear(w, cfg.latent_dim)
        self.n_cond = n_cond

    def network(
        self, x: torch.Tensor, t: torch.Tensor, c: torch.Tensor, omega: torch.Tensor, ref: torch.Tensor | None
    ) -> torch.Tensor:
        """F(x_t, t, c, omega, I): x (B, n, d), t (B,), c (B, 384), omega (B,), ref (B, n, d)."""
        w = self.cfg.width
        tokens = [self.time_mlp(timestep_embedding(t * 1000.0, w))[:, None], self.text_mlp(c)[:, None]]
        if self.omega_mlp is not None:
            tokens.append(
                self.omega_mlp(timestep_embedding(omega * (1000.0 / self.cfg.omega_max), w))[:, None]
            )
        tokens.append(self.latent_in(x))
        h = torch.cat(tokens, dim=1) + self.pos
        n = self.n_cond
        for k, block in enumerate(self.blocks):
            if self.cfg.cluster_guidance and ref is not None:
                add = self.ref_proj[k](ref)
                h = torch.cat([h[:, :n], h[:, n:] + add], dim=1)
            h = block(h)
        return self.out(self.norm(h[:, n:]))

    def scalings(self, t: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """c_skip, c_out of eq. 11 (time counted from eps, see mlct.models.sampler.c_skip), (B, 1, 1)."""
        st = self.schedule.time_scale * (t - self.schedule.eps)
        e2 = self.schedule.eta**2
        return (e2 / (st**2 + e2))[:, None, None], (st / torch.sqrt(st**2 + e2))[:, None, None]

    def forward(
        self,
        x: torch.Tensor,
        t: torch.Tensor,
        c: torch.Tensor,
        omega: torch.Tensor,
        ref: torch.Tensor | None = None,
    ) -> torch.Tensor:
        f = self.network(x, t, c, omega, ref)
        if self.cfg.parameterization == "eps":
            return f
        c_skip, c_out = self.scalings(t)
        return c_skip * x + c_out * f
