import { describe, expect, it } from 'vitest';
import { Quaternion, Vector3 } from 'three';
import { bestFitRotation, symmetricEigen4 } from '../../../web/src/render/bestFitRotation';
import { seededRandom } from './helpers/syntheticMotion';

const angleBetween = (a: Quaternion, b: Quaternion) => 2 * Math.acos(Math.min(1, Math.abs(a.dot(b))));

describe('bestFitRotation', () => {
  it('recovers the rotation that maps two coplanar directions (the pelvis case)', () => {
    const truth = new Quaternion(0.3, -0.5, 0.2, 0.7).normalize();
    const sources = [new Vector3(1, -1.5, 0), new Vector3(-1, -1.5, 0), new Vector3(0, 1, 0)];
    const targets = sources.map((s) => s.clone().applyQuaternion(truth));
    expect(angleBetween(bestFitRotation(sources, targets), truth)).toBeLessThan(1e-9);
  });

  it('recovers random rotations, including half turns', () => {
    const random = seededRandom(7);
    const sources = [new Vector3(0.3, 0.9, 0.1), new Vector3(1, 0.2, -0.1), new Vector3(-1, 0.2, 0.05)];
    const halfTurn = new Quaternion(0, 1, 0, 0);
    const cases = [halfTurn, ...Array.from({ length: 50 }, () =>
      new Quaternion(random() - 0.5, random() - 0.5, random() - 0.5, random() - 0.5).normalize())];
    for (const truth of cases) {
      const targets = sources.map((s) => s.clone().applyQuaternion(truth));
      expect(angleBetween(bestFitRotation(sources, targets), truth)).toBeLessThan(1e-7);
    }
  });

  it('splits the error between inconsistent children instead of favouring one', () => {
    // Two targets each 10 degrees off their sources in opposite senses about Z: the fit is the identity.
    const tilt = (v: Vector3, a: number) => v.clone().applyQuaternion(new Quaternion().setFromAxisAngle(new Vector3(0, 0, 1), a));
    const sources = [new Vector3(1, 0, 0), new Vector3(0, 1, 0)];
    const targets = [tilt(sources[0], 0.17), tilt(sources[1], -0.17)];
    // About Z the two errors cancel; the solution must not turn about Z.
    const fit = bestFitRotation(sources, targets);
    expect(angleBetween(fit, new Quaternion())).toBeLessThan(1e-9);
  });

  it('rejects mismatched inputs', () => {
    expect(() => bestFitRotation([new Vector3(1, 0, 0)], [])).toThrow(/matching/);
  });
});

describe('symmetricEigen4', () => {
  it('diagonalises a symmetric matrix: A v = lambda v for every pair', () => {
    const a = [[4, 1, -2, 2], [1, 2, 0, 1], [-2, 0, 3, -2], [2, 1, -2, -1]];
    const { values, vectors } = symmetricEigen4(a);
    for (let k = 0; k < 4; k++) {
      for (let r = 0; r < 4; r++) {
        const av = a[r].reduce((sum, x, c) => sum + x * vectors[c][k], 0);
        expect(av).toBeCloseTo(values[k] * vectors[r][k], 10);
      }
    }
  });
});
