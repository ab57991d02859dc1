/**
 * Seeded Gaussian noise, bit-for-bit the generator of python/mlct/inference/noise.py
 * (docs/CONTRACT.md, "Noise generator"): mulberry32 on a uint32 seed, then
 * Box-Muller. Pure: the same (seed, count) always gives the same numbers.
 */

/** mulberry32's Weyl-sequence increment (odd, so the state visits all 2^32 values). */
const WEYL_INCREMENT = 0x6d2b79f5;
const TWO_POW_32 = 4294967296;

/** A uint32 stream; each call advances a private copy of the state only. */
export function mulberry32(seed: number): () => number {
  if (!Number.isInteger(seed) || seed < 0 || seed >= TWO_POW_32) {
    throw new RangeError(`noise seed must be an integer in [0, 2^32 - 1], got ${seed}`);
  }
  let state = seed >>> 0;
  return () => {
    state = (state + WEYL_INCREMENT) >>> 0;
    let z = state;
    z = Math.imul(z ^ (z >>> 15), z | 1);
    // `z + imul(..)` is an exact double sum of two int32s; `^=` wraps it mod 2^32.
    z ^= z + Math.imul(z ^ (z >>> 7), z | 61);
    return (z ^ (z >>> 14)) >>> 0;
  };
}

/** Uniform in the open interval (0, 1): the +0.5 keeps ln(u) finite in Box-Muller. */
export function uniformFrom(next: () => number): number {
  return (next() + 0.5) / TWO_POW_32;
}

/**
 * `count` standard normal samples (float64) from a generator seeded with `seed`.
 * Pairs come out as r cos(2 pi u2), r sin(2 pi u2); an odd count drops the last sin.
 */
export function gaussians(seed: number, count: number): Float64Array {
  if (!Number.isInteger(count) || count < 0) {
    throw new RangeError(`gaussian count must be a non-negative integer, got ${count}`);
  }
  const next = mulberry32(seed);
  const out = new Float64Array(count);
  for (let i = 0; i < count; i += 2) {
    const u1 = uniformFrom(next);
    const u2 = uniformFrom(next);
    const r = Math.sqrt(-2 * Math.log(u1));
    out[i] = r * Math.cos(2 * Math.PI * u2);
    if (i + 1 < count) out[i + 1] = r * Math.sin(2 * Math.PI * u2);
  }
  return out;
}
