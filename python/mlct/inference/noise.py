"""Seeded Gaussian noise that the browser reproduces bit for bit.

numpy's generators cannot be replayed in TypeScript, so a generation's noise comes from
mulberry32 (a 32-bit PRNG small enough to port exactly) and Box-Muller. The algorithm is
fixed in docs/CONTRACT.md; web/src/noise.ts is its line-by-line port.
"""

from __future__ import annotations

import math

import numpy as np

_MASK = 0xFFFFFFFF


def _imul(a: int, b: int) -> int:
    """32-bit multiply with wrap-around, as JavaScript's Math.imul (unsigned result)."""
    return (a * b) & _MASK


class Mulberry32:
    """The mulberry32 generator on a uint32 state."""

    def __init__(self, seed: int) -> None:
        if not 0 <= int(seed) <= _MASK:
            raise ValueError(f"seed must be an integer in [0, {_MASK}], got {seed}")
        self.state = int(seed)

    def next_uint32(self) -> int:
        self.state = (self.state + 0x6D2B79F5) & _MASK
        z = self.state
        z = _imul(z ^ (z >> 15), z | 1)
        z ^= (z + _imul(z ^ (z >> 7), z | 61)) & _MASK
        return (z ^ (z >> 14)) & _MASK

    def uniform(self) -> float:
        """A float in the open interval (0, 1): the +0.5 keeps log() finite."""
        return (self.next_uint32() + 0.5) / 4294967296.0


def gaussians(seed: int, count: int) -> np.ndarray:
    """`count` standard normal float64 values from `seed` (Box-Muller, cos then sin)."""
    if count < 0:
        raise ValueError(f"count must be >= 0, got {count}")
    rng = Mulberry32(seed)
    out = np.empty(count, dtype=np.float64)
    i = 0
    while i < count:
        u1, u2 = rng.uniform(), rng.uniform()
        r = math.sqrt(-2.0 * math.log(u1))
        out[i] = r * math.cos(2.0 * math.pi * u2)
        if i + 1 < count:
            out[i + 1] = r * math.sin(2.0 * math.pi * u2)
        i += 2
    return out


def generation_noise(seed: int, nfe: int, shape: tuple[int, ...]) -> np.ndarray:
    """The noise of one generation: (nfe, *shape), drawn as one stream (CONTRACT.md)."""
    size = int(np.prod(shape))
    return gaussians(seed, nfe * size).reshape((nfe, *shape))
