"""Stage 1 (MLCT section 4.1): a transformer motion autoencoder whose latent is bounded and
quantized, z = round(l * tanh(E(x))) / l, with a straight-through gradient; or, for the
ablation, the same network as a KL-VAE.

Encoder: frames (optionally downsampled by strided 1-D convolutions, for CPU budgets) plus n
learnable query tokens through a transformer encoder; the n query outputs are the latent.
Decoder: the n latent tokens plus one learned query per output frame through a transformer
encoder; queries past the motion's length are masked out of attention (MLD's masking), so the
decoder knows the length; an MLP head maps queries to features (upsampled back to frames).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import nn


@dataclass(frozen=True)
class AutoencoderConfig:
    feature_dim: int = 263
    max_frames: int = 196
    latent_tokens: int = 4  # n
    latent_dim: int = 256  # d
    width: int = 256
    layers: int = 7  # per side
    # the decoder's transformer layers when it needs more than the encoder (0 = `layers`).
    # ae_cpu_v4's latents hold the small fast waves, but its 3-layer decoder cannot decode them
    # next to everything else (alone, fine-tuned on them, it can): ae_cpu_v5_half grew it to 6
    decoder_layers: int = 0
    heads: int = 8
    ff: int = 1024
    dropout: float = 0.1
    downsample: int = 1  # temporal stride of the conv stem (1, 2, 4, 8 or 16)
    kind: str = "quantized"  # "quantized" | "kl"
    levels: int = 256  # l: 2l+1 states per latent value
    # the decoder's per-frame queries: "learned" (MLD's, random init) or "sinusoid" (the encoder's
    # sinusoidal positions plus a learned offset), which hands the decoder a basis of phases from
    # the first step, so periodic motion (gait, waving) is not averaged into a mean pose
    decoder_queries: str = "learned"

    def __post_init__(self) -> None:
        if self.kind not in ("quantized", "kl"):
            raise ValueError(f"autoencoder kind must be 'quantized' or 'kl', got {self.kind!r}")
        if self.decoder_queries not in ("learned", "sinusoid"):
            raise ValueError(f"decoder_queries must be 'learned' or 'sinusoid', got {self.decoder_queries!r}")
        if self.decoder_layers < 0:
            raise ValueError(f"decoder_layers must be >= 0 (0: as many as layers), got {self.decoder_layers}")
        if self.downsample not in (1, 2, 4, 8, 16):
            raise ValueError(f"downsample must be 1, 2, 4, 8 or 16, got {self.downsample}")

    @property
    def tokens(self) -> int:
        """Frame tokens after the conv stem for max_frames (inputs are padded to a multiple)."""
        return -(-self.max_frames // self.downsample)


def quantize(x: torch.Tensor, levels: int) -> torch.Tensor:
    """round(l * tanh(x)) / l with the straight-through estimator: forward on the 2l+1 grid,
    backward the gradient of tanh alone (the round counts as identity)."""
    y = torch.tanh(x)
    return y + (torch.round(y * levels) / levels - y).detach()


def sinusoid(length: int, dim: int) -> torch.Tensor:
    pos = torch.arange(length, dtype=torch.float32)[:, None]
    freq = torch.exp(torch.arange(0, dim, 2, dtype=torch.float32) * (-math.log(10000.0) / dim))
    pe = torch.zeros(length, dim)
    pe[:, 0::2] = torch.sin(pos * freq)
    pe[:, 1::2] = torch.cos(pos * freq)
    return pe


def _transformer(cfg: AutoencoderConfig, layers: int = 0) -> nn.TransformerEncoder:
    layer = nn.TransformerEncoderLayer(
        cfg.width, cfg.heads, cfg.ff, cfg.dropout, activation="gelu", batch_first=True, norm_first=True
    )
    return nn.TransformerEncoder(layer, layers or cfg.layers, enable_nested_tensor=False)


class MotionEncoder(nn.Module):
    def __init__(self, cfg: AutoencoderConfig):
        super().__init__()
        self.cfg = cfg
        stem: list[nn.Module] = [nn.Linear(cfg.feature_dim, cfg.width)]
        self.stem = nn.Sequential(*stem)
        convs = []
        for _ in range(int(math.log2(cfg.downsample))):
            convs += [nn.Conv1d(cfg.width, cfg.width, 4, stride=2, padding=1), nn.GELU()]
        self.down = nn.Sequential(*convs)
        self.queries = nn.Parameter(torch.randn(cfg.latent_tokens, cfg.width) * 0.02)
        self.register_buffer("pos", sinusoid(cfg.tokens, cfg.width), persistent=False)
        self.body = _transformer(cfg)
        self.norm = nn.LayerNorm(cfg.width)
        out = cfg.latent_dim * (2 if cfg.kind == "kl" else 1)
        self.head = nn.Linear(cfg.width, out)

    def forward(self, x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """x (B, T, F) normalised features, mask (B, T) valid frames -> (B, n, d or 2d) pre-latent."""
        b, t, _ = x.shape
        h = self.stem(x) * mask[..., None]
        if self.cfg.downsample > 1:
            h = self.down(h.transpose(1, 2)).transpose(1, 2)
            mask = mask[:, :: self.cfg.downsample][:, : h.shape[1]]
        h = h + self.pos[: h.shape[1]]
        seq = torch.cat([self.queries.expand(b, -1, -1), h], dim=1)
        pad = torch.cat([torch.zeros(b, self.cfg.latent_tokens, dtype=torch.bool, device=x.device), ~mask], 1)
        out = self.body(seq, src_key_padding_mask=pad)
        return self.head(self.norm(out[:, : self.cfg.latent_tokens]))


class MotionDecoder(nn.Module):
    def __init__(self, cfg: AutoencoderConfig):
        super().__init__()
        self.cfg = cfg
        self.n_queries = cfg.tokens
        self.latent_in = nn.Linear(cfg.latent_dim, cfg.width)
        self.latent_pos = nn.Parameter(torch.randn(cfg.latent_tokens, cfg.width) * 0.02)
        self.queries = nn.Parameter(torch.randn(self.n_queries, cfg.width) * 0.02)
        phase = sinusoid(self.n_queries, cfg.width)
        if cfg.decoder_queries == "learned":
            phase = torch.zeros_like(phase)
        self.register_buffer("query_pos", phase, persistent=False)
        self.body = _transformer(cfg, cfg.decoder_layers)
        self.norm = nn.LayerNorm(cfg.width)
        ups = []
        for _ in range(int(math.log2(cfg.downsample))):
            ups += [nn.ConvTranspose1d(cfg.width, cfg.width, 4, stride=2, padding=1), nn.GELU()]
        self.up = nn.Sequential(*ups)
        self.head = nn.Sequential(
            nn.Linear(cfg.width, cfg.width), nn.GELU(), nn.Linear(cfg.width, cfg.feature_dim)
        )

    def forward(self, z: torch.Tensor, lengths: torch.Tensor, frames: int | None = None) -> torch.Tensor:
        """z (B, n, d), lengths (B,) frames -> (B, frames, F) normalised features (frames defaults
        to max_frames; outputs past each length are not meaningful)."""
        b = z.shape[0]
        ds = self.cfg.downsample
        frames = frames or self.cfg.max_frames
        q = min(-(-frames // ds), self.n_queries)
        lat = self.latent_in(z) + self.latent_pos
        queries = self.queries[:q] + self.query_pos[:q]
        seq = torch.cat([lat, queries.expand(b, -1, -1)], dim=1)
        valid = torch.arange(q, device=z.device)[None] * ds < lengths[:, None]
        pad = torch.cat(
            [torch.zeros(b, self.cfg.latent_tokens, dtype=torch.bool, device=z.device), ~valid], 1
        )
        h = self.norm(self.body(seq, src_key_padding_mask=pad)[:, self.cfg.latent_tokens :])
        if ds > 1:
            h = self.up(h.transpose(1, 2)).transpose(1, 2)
        return self.head(h[:, :frames])


class MotionAutoencoder(nn.Module):
    def __init__(self, cfg: AutoencoderConfig):
        super().__init__()
        self.cfg = cfg
        self.encoder = MotionEncoder(cfg)
        self.decoder = MotionDecoder(cfg)

    def encode(self, x: torch.Tensor, mask: torch.Tensor, sample: bool = False) -> tuple[torch.Tensor, dict]:
        """-> latent (B, n, d) and extras (KL terms for the VAE). Quantized latents lie in [-1, 1]."""
        h = self.encoder(x, mask)
        if self.cfg.kind == "quantized":
            return quantize(h, self.cfg.levels), {}
        mu, logvar = h.chunk(2, dim=-1)
        logvar = logvar.clamp(-10, 10)
        z = mu + torch.randn_like(mu) * torch.exp(0.5 * logvar) if sample else mu
        kl = 0.5 * (mu.pow(2) + logvar.exp() - 1 - logvar).sum(-1).mean()
        return z, {"kl": kl}

    def decode(self, z: torch.Tensor, lengths: torch.Tensor, frames: int | None = None) -> torch.Tensor:
        return self.decoder(z, lengths, frames)

    def forward(self, x: torch.Tensor, mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, dict]:
        z, extras = self.encode(x, mask, sample=self.training)
        lengths = mask.sum(1)
        return self.decode(z, lengths, x.shape[1]), z, extras


def load_growing_decoder(model: MotionAutoencoder, state: dict[str, torch.Tensor]) -> list[int]:
    """Load `state` into `model` whose decoder may have more transformer layers than the one that
    wrote it. The extra layers start as the identity (pre-norm layers with zero output projections
    add nothing to the residual stream), so the grown model decodes exactly as the old one did
    before it trains. Returns the indices of the new layers; anything else that does not fit is
    an error (RuntimeError, as from load_state_dict)."""
    missing, unexpected = model.load_state_dict(state, strict=False)
    prefix = "decoder.body.layers."

    def layer_of(key: str) -> int | None:
        return int(key[len(prefix) :].split(".")[0]) if key.startswith(prefix) else None

    kept = {i for k in state if (i := layer_of(k)) is not None}
    grown = sorted({i for k in missing if (i := layer_of(k)) is not None and i not in kept})
    other = [k for k in missing if layer_of(k) not in grown]
    if unexpected or other or (grown and min(grown) != len(kept)):
        raise RuntimeError(f"state does not fit: missing {other or missing[:4]}, unexpected {unexpected[:4]}")
    for i in grown:
        layer = model.decoder.body.layers[i]
        for lin in (layer.self_attn.out_proj, layer.linear2):
            nn.init.zeros_(lin.weight)
            nn.init.zeros_(lin.bias)
    return grown
