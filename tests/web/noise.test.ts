import { describe, expect, it } from 'vitest';
import { gaussians, mulberry32, uniformFrom } from '../../web/src/noise';
import { missingReason, vectorCases, vectorsPresent } from './helpers/files';

interface NoiseCase {
  seed: number;
  count: number;
  values: number[];
}

describe('noise (mulberry32 + Box-Muller)', () => {
  it.skipIf(!vectorsPresent('noise.json'))(`equals Python's tests/vectors/noise.json${vectorsPresent('noise.json') ? '' : ` (skipped: ${missingReason('tests/vectors/noise.json')})`}`, () => {
    const cases = vectorCases<NoiseCase>('noise.json');
    expect(cases.length).toBeGreaterThan(0);
    for (const c of cases) {
      const values = gaussians(c.seed, c.count);
      expect(values.length).toBe(c.values.length);
      // The file rounds to 12 decimals, and JS and C libm may differ in the last bit of log/cos/sin.
      const worst = c.values.reduce((w, expected, i) => Math.max(w, Math.abs((values[i] as number) - expected)), 0);
      expect(worst, `seed ${c.seed}: max abs error`).toBeLessThan(1e-11);
    }
  });

  it('matches the reference mulberry32 stream for seed 0', () => {
    // The widely published mulberry32 (Tommy Ettinger) returns these for seed 0, divided by 2^32.
    const next = mulberry32(0);
    const firstThree = [next(), next(), next()].map((v) => v / 4294967296);
    expect(firstThree[0]).toBeCloseTo(0.26642920868471265, 15);
    expect(firstThree[1]).toBeCloseTo(0.0003297457005828619, 15);
    expect(firstThree[2]).toBeCloseTo(0.2232720274478197, 15);
  });

  it('draws uniforms strictly inside (0, 1) and drops the last sine on odd counts', () => {
    expect(uniformFrom(() => 0)).toBeGreaterThan(0);
    expect(uniformFrom(() => 4294967295)).toBeLessThan(1);
    const odd = gaussians(7, 5);
    const even = gaussians(7, 6);
    expect(Array.from(odd)).toEqual(Array.from(even.subarray(0, 5)));
  });

  it('rejects seeds outside uint32 with a clear message', () => {
    expect(() => gaussians(-1, 4)).toThrow(/seed must be an integer in \[0, 2\^32 - 1\]/);
    expect(() => gaussians(2 ** 32, 4)).toThrow(/seed/);
    expect(() => gaussians(1.5, 4)).toThrow(/seed/);
  });
});
