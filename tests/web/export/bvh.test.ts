import { describe, expect, it } from 'vitest';
import { BVHLoader } from 'three/examples/jsm/loaders/BVHLoader.js';
import { exportBVH } from '../../../web/src/export/bvh';
import { loadBVH, parseBVHNumbers } from './bvhReadBack';
import {
  armsDownSpec, boneScales, FPS, jitter, jointsFromTrack, maxJointError, randomTrack, SMPL_NAMES, tPoseSpec, walkTrack,
} from '../render/helpers/syntheticMotion';
import { sampleClipPositions } from '../render/helpers/sampleClip';

/** Reads BVH text with three.js's BVHLoader (corrected as docs/EXPORTS.md says) and samples joint world positions per frame. */
function readBack(text: string, frames: number, fps: number, load = loadBVH): Float64Array {
  const { skeleton, clip } = load(text);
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
    // 6 channels per joint (position, then rotation), one line per frame.
    const rows = lines.slice(motion + 3).filter((l) => l.length > 0);
    expect(rows).toHaveLength(5);
    rows.forEach((row) => expect(row.split(' ')).toHaveLength(6 * 22));
    expect(lines.filter((l) => l.trim() === 'CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation')).toHaveLength(22);
    expect(lines.filter((l) => l.trim() === 'End Site')).toHaveLength(5); // head, 2 wrists, 2 toes
  });

  it('scales lengths with unitScale (centimetres)', () => {
    const joints = jointsFromTrack(walkTrack(10), boneScales(1));
    const text = exportBVH(joints, 10, FPS, tPoseSpec(), { unitScale: 100 });
    const metres = readBack(text, 10, FPS).map((v) => v / 100);
    expect(maxJointError(metres, joints)).toBeLessThan(1e-3);
  });

  it('reproduces stretching generated bones within 1 mm (position channels on every joint)', () => {
    const joints = jitter(jointsFromTrack(walkTrack(40), boneScales(2)), 0.02, 9);
    const text = exportBVH(joints, 40, FPS, tPoseSpec());
    expect(maxJointError(readBack(text, 40, FPS), joints)).toBeLessThan(1e-3);
    // BVHLoader as it is adds each OFFSET to the position channels: docs/EXPORTS.md's correction is needed.
    expect(maxJointError(readBack(text, 40, FPS, (t) => new BVHLoader().parse(t)), joints)).toBeGreaterThan(0.05);
  });

  it('writes the bind pose as OFFSETs: bone directions of the rest pose, End Sites continuing the leaves', () => {
    const joints = jointsFromTrack(walkTrack(20), boneScales(3));
    const spec = tPoseSpec();
    const bvh = parseBVHNumbers(exportBVH(joints, 20, FPS, spec));
    expect(bvh.offsets.get('pelvis')).toEqual([0, 0, 0]);
    const rest = (j: number) => spec.restPose[j].map((v, k) => v - spec.restPose[spec.parents[j]][k]);
    const cosine = (a: number[], b: number[]) =>
      (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) / Math.hypot(...a) / Math.hypot(...b);
    // A joint whose parent has one child sits along the parent's rest bone direction.
    SMPL_NAMES.forEach((name, j) => {
      const p = spec.parents[j];
      if (p <= 0 || spec.parents.filter((q) => q === p).length > 1) return;
      expect(cosine(bvh.offsets.get(name)!, rest(j))).toBeGreaterThan(1 - 1e-9);
    });
    expect([...bvh.endSites.keys()].sort()).toEqual(['head', 'l_foot', 'l_wrist', 'r_foot', 'r_wrist']);
    for (const [name, end] of bvh.endSites) {
      const incoming = bvh.offsets.get(name)!;
      expect(cosine(end, incoming)).toBeGreaterThan(1 - 1e-9);
      expect(Math.hypot(...end)).toBeCloseTo(Math.max(Math.hypot(...incoming) / 2, 0.01), 5);
    }
  });
});

/** BVHLoader as it comes (no correction): what a user of three.js gets. */
const plainLoader = (text: string) => new BVHLoader().parse(text);
/** Six decimals of metres and degrees, summed along a chain of eight bones: tens of micrometres. */
const FILE_PRECISION = 5e-5;
const BRANCHES = ['pelvis_to_l_hip', 'pelvis_to_r_hip', 'spine3_to_l_collar', 'spine3_to_r_collar'];

describe('exportBVH rotation-only (cleaned motions: fixed bones)', () => {
  it('read by BVHLoader with its default settings, reproduces a walk within 1 mm', () => {
    const joints = jointsFromTrack(walkTrack(100), boneScales(11));
    const text = exportBVH(joints, 100, FPS, tPoseSpec(), { rotationOnly: true });
    expect(maxJointError(readBack(text, 100, FPS, plainLoader), joints)).toBeLessThan(FILE_PRECISION);
  });

  it('reproduces random poses (all Euler ranges, near gimbal lock) within 1 mm', () => {
    const joints = jointsFromTrack(randomTrack(60, 12), boneScales(13));
    const text = exportBVH(joints, 60, FPS, armsDownSpec(), { rotationOnly: true });
    expect(maxJointError(readBack(text, 60, FPS, plainLoader), joints)).toBeLessThan(FILE_PRECISION);
  });

  it('in centimetres too', () => {
    const joints = jointsFromTrack(walkTrack(10), boneScales(1));
    const text = exportBVH(joints, 10, FPS, tPoseSpec(), { rotationOnly: true, unitScale: 100 });
    expect(maxJointError(readBack(text, 10, FPS, plainLoader).map((v) => v / 100), joints)).toBeLessThan(FILE_PRECISION);
  });

  it('positions on the root only, rotations below it, a branch joint per extra child of pelvis and spine3', () => {
    const joints = jointsFromTrack(walkTrack(5), boneScales(1));
    const bvh = parseBVHNumbers(exportBVH(joints, 5, FPS, tPoseSpec(), { rotationOnly: true }));
    const perJoint = parseBVHNumbers(exportBVH(joints, 5, FPS, tPoseSpec()));
    expect(bvh.names.filter((n) => !BRANCHES.includes(n))).toEqual(perJoint.names); // the same 22, in the same order
    expect([...bvh.names].sort()).toEqual([...SMPL_NAMES, ...BRANCHES].sort());
    expect(bvh.channels.get('pelvis')).toEqual(['Xposition', 'Yposition', 'Zposition', 'Zrotation', 'Xrotation', 'Yrotation']);
    for (const name of bvh.names.slice(1)) expect(bvh.channels.get(name)).toEqual(['Zrotation', 'Xrotation', 'Yrotation']);
    for (const name of BRANCHES) expect(bvh.offsets.get(name)).toEqual([0, 0, 0]);
    // Each branch joint comes just before the joint it carries.
    for (const name of BRANCHES) expect(bvh.names[bvh.names.indexOf(name) + 1]).toBe(name.split('_to_')[1]);
    bvh.motion.forEach((row) => expect(row).toHaveLength(6 + 3 * 25));
  });

  it('refuses a motion whose bones change length, saying which', () => {
    const joints = jitter(jointsFromTrack(walkTrack(40), boneScales(2)), 0.02, 9);
    expect(() => exportBVH(joints, 40, FPS, tPoseSpec(), { rotationOnly: true }))
      .toThrow(/^bone \w+->\w+ changes length by \d+\.\d\d mm: a rotation-only BVH needs fixed bone lengths \(a cleaned motion\); write this one with per-joint positions$/);
  });
});

describe('exportBVH number format', () => {
  it('never writes negative zeros', () => {
    const joints = jointsFromTrack(walkTrack(5), boneScales(1));
    expect(exportBVH(joints, 5, FPS, tPoseSpec())).not.toMatch(/(^|\s)-0\.0+(\s|$)/m);
  });
});
