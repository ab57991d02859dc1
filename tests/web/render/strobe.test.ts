import { describe, expect, it } from 'vitest';
import { Color, InstancedMesh, Matrix4, Vector3 } from 'three';
import { checkMotionSpec } from '../../../web/src/render/motionSpec';
import { buildStrobe, segmentMatrix, strobeFrames, strobeShade } from '../../../web/src/render/strobe';
import { boneScales, jointsFromTrack, tPoseSpec, walkTrack } from './helpers/syntheticMotion';

describe('strobe', () => {
  it('spreads frames from the first to the last without repeats', () => {
    expect(strobeFrames(100, 10)).toEqual([0, 11, 22, 33, 44, 55, 66, 77, 88, 99]);
    expect(strobeFrames(5, 10)).toEqual([0, 1, 2, 3, 4]);
    expect(strobeFrames(1, 10)).toEqual([0]);
  });

  it('darkens with time', () => {
    const hsl = { h: 0, s: 0, l: 0 };
    const lightness = [0, 1, 2, 3].map((i) => strobeShade(i, 4, new Color()).getHSL(hsl).l);
    for (let i = 1; i < 4; i++) expect(lightness[i]).toBeLessThan(lightness[i - 1]);
  });

  it('places a unit cylinder exactly between two points', () => {
    const a = new Vector3(0.1, 0.2, 0.3);
    const b = new Vector3(-0.4, 1.0, 0.7);
    const m: Matrix4 = segmentMatrix(a, b, 0.01);
    expect(new Vector3(0, -0.5, 0).applyMatrix4(m).distanceTo(a)).toBeLessThan(1e-12);
    expect(new Vector3(0, 0.5, 0).applyMatrix4(m).distanceTo(b)).toBeLessThan(1e-12);
  });

  it('builds one stick per bone and one ball per joint for each ghost, ball centres on the joints', () => {
    const skeleton = checkMotionSpec(tPoseSpec());
    const joints = jointsFromTrack(walkTrack(60), boneScales(1));
    const group = buildStrobe(skeleton, joints, 60, 8);
    const [sticks, balls] = group.children as InstancedMesh[];
    expect(sticks.count).toBe(8 * 21);
    expect(balls.count).toBe(8 * 22);
    const m = new Matrix4();
    const last = strobeFrames(60, 8)[7];
    balls.getMatrixAt(7 * 22 + 20, m);
    expect(new Vector3().setFromMatrixPosition(m).distanceTo(new Vector3().fromArray(joints, (last * 22 + 20) * 3))).toBeLessThan(1e-6);
  });
});
