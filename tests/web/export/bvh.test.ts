import { describe, expect, it } from 'vitest';
import { BVHLoader } from 'three/examples/jsm/loaders/BVHLoader.js';
import { exportBVH } from '../../../web/src/export/bvh';
import {
  armsDownSpec, boneScales, FPS, jitter, jointsFromTrack, maxJointError, randomTrack, SMPL_NAMES, tPoseSpec, walkTrack,
} from '../render/helpers/syntheticMotion';
import { sampleClipPositions } from '../render/helpers/sampleClip';

/** Reads BVH text with three.js's BVHLoader and samples joint world positions per frame. */
function readBack(text: string, frames: number, fps: number): Float64Array {
  const { skeleton, clip } = new BVHLoader().parse(text);
  const byName = new Map(skeleton.bones.map((b) => [b.name, b]));
  const joints = SMPL_NAMES.map((name) => {
    const bone = byName.get(name);
    if (!bone) throw new Error(`BVH lost joint ${name}`);
    return bone;
  });
  return sampleClipPositions(skeleton.bones[0], clip, joints, frames, fps);
}

describe('exportBVH', () => {
  it('read back by BVHLoader, reproduces a walk with other bone lengths within 1 mm', () => {
    const joints = jointsFromTrack(walkTrack(100), boneScales(11));
    const text = exportBVH(joints, 100, FPS, tPoseSpec());
    expect(maxJointError(readBack(text, 100, FPS), joints)).toBeLessThan(1e-3);
  });

  it('reproduces random poses (all Euler ranges, near gimbal lock) within 1 mm', () => {
    const joints = jointsFromTrack(randomTrack(60, 12), boneScales(13));
    const text = exportBVH(joints, 60, FPS, armsDownSpec());
    expect(maxJointError(readBack(text, 60, FPS), joints)).toBeLessThan(1e-3);
  });

  it('writes the header a BVH reader expects', () => {
    const joints = jointsFromTrack(walkTrack(5), boneScales(1));
    const lines = exportBVH(joints, 5, FPS, tPoseSpec()).split('\n');
    expect(lines[0]).toBe('HIERARCHY');
    expect(lines[1]).toBe('ROOT pelvis');
    const motion = lines.indexOf('MOTION');
    expect(lines.slice(motion + 1, motion + 3)).toEqual(['Frames: 5', 'Frame Time: 0.05000000']);
    // 6 root channels + 3 per other joint, one line per frame.
    const rows = lines.slice(motion + 3).filter((l) => l.length > 0);
    expect(rows).toHaveLength(5);
    rows.forEach((row) => expect(row.split(' ')).toHaveLength(6 + 3 * 21));
    expect(lines.filter((l) => l.trim() === 'End Site')).toHaveLength(5); // head, 2 wrists, 2 toes
  });

  it('scales lengths with unitScale (centimetres)', () => {
    const joints = jointsFromTrack(walkTrack(10), boneScales(1));
    const text = exportBVH(joints, 10, FPS, tPoseSpec(), { unitScale: 100 });
    const metres = readBack(text, 10, FPS).map((v) => v / 100);
    expect(maxJointError(metres, joints)).toBeLessThan(1e-3);
  });

  it('on stretching generated bones, stays within the stretch (fixed BVH offsets)', () => {
    const amplitude = 0.005;
    const joints = jitter(jointsFromTrack(walkTrack(40), boneScales(2)), amplitude, 9);
    const error = maxJointError(readBack(exportBVH(joints, 40, FPS, tPoseSpec()), 40, FPS), joints);
    // Each joint's error sums its chain's length changes: bounded by a few jitter widths.
    expect(error).toBeGreaterThan(1e-4);
    expect(error).toBeLessThan(0.1);
  });
});

describe('exportBVH number format', () => {
  it('never writes negative zeros', () => {
    const joints = jointsFromTrack(walkTrack(5), boneScales(1));
    expect(exportBVH(joints, 5, FPS, tPoseSpec())).not.toMatch(/(^|\s)-0\.0+(\s|$)/m);
  });
});
