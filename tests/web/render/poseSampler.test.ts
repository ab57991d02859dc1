import { describe, expect, it } from 'vitest';
import { Object3D, Quaternion } from 'three';
import type { SolvedMotion } from '../../../web/src/render/boneSolver';
import { applyPose, frameBlend } from '../../../web/src/render/poseSampler';

describe('frameBlend', () => {
  it('finds the two 20 fps keys around a 60 fps display time', () => {
    expect(frameBlend(1 / 60, 20, 40)).toEqual({ from: 0, to: 1, alpha: expect.closeTo(1 / 3, 12) });
    expect(frameBlend(0.1, 20, 40)).toEqual({ from: 2, to: 3, alpha: 0 });
  });

  it('clamps before the start and after the end', () => {
    expect(frameBlend(-1, 20, 40)).toEqual({ from: 0, to: 1, alpha: 0 });
    expect(frameBlend(99, 20, 40)).toEqual({ from: 39, to: 39, alpha: 0 });
  });
});

describe('applyPose', () => {
  it('slerps rotations and lerps translations between keys', () => {
    const half = new Quaternion().setFromAxisAngle({ x: 0, y: 1, z: 0 } as never, Math.PI / 2);
    const solved: SolvedMotion = {
      frames: 2, fps: 20, jointCount: 1,
      rotations: Float32Array.from([0, 0, 0, 1, half.x, half.y, half.z, half.w]),
      translations: Float32Array.from([0, 1, 0, 2, 1, 0]),
    };
    const bone = new Object3D();
    applyPose(solved, 0.025, [bone]);
    expect(bone.position.toArray()).toEqual([1, 1, 0]);
    const quarter = new Quaternion().setFromAxisAngle({ x: 0, y: 1, z: 0 } as never, Math.PI / 4);
    // Components, not angleTo: acos near 1 turns float32 key rounding into 1e-4 rad.
    bone.quaternion.toArray().forEach((v, k) => expect(v).toBeCloseTo(quarter.toArray()[k], 6));
  });
});
