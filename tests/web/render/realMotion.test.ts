/**
 * The solver and exporters on real motion: a corpus walk kept as a fixture, and, when
 * the corpus is present (data/ is not in git), a sample of its clips.
 */
import { existsSync, readdirSync, readFileSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { describe, expect, it } from 'vitest';
import { BVHLoader } from 'three/examples/jsm/loaders/BVHLoader.js';
import { exportBVH } from '../../../web/src/export/bvh';
import { cleanupMotion } from '../../../web/src/motion/cleanup';
import { loadBVH } from '../export/bvhReadBack';
import { forwardKinematics, solveMotion } from '../../../web/src/render/boneSolver';
import { checkMotionSpec, type MotionSpec } from '../../../web/src/render/motionSpec';
import { armsDownSpec, maxJointError, SMPL_NAMES, tPoseSpec } from './helpers/syntheticMotion';
import { readNpyFloat32 } from './helpers/npy';
import { sampleClipPositions } from './helpers/sampleClip';

const HERE = dirname(fileURLToPath(import.meta.url));
const fixture = JSON.parse(readFileSync(join(HERE, 'fixtures/walk-left-normal.json'), 'utf8')) as {
  fps: number; frames: number; joints: number[];
};
const walk = Float32Array.from(fixture.joints);
const CORPUS = join(HERE, '../../../data/bandai-hml/new_joints');
const CORPUS_SAMPLE = 12;

function bvhRoundTrip(joints: Float32Array, frames: number, fps: number, spec: MotionSpec): number {
  const { skeleton, clip } = loadBVH(exportBVH(joints, frames, fps, spec));
  const bones = SMPL_NAMES.map((name) => skeleton.bones.find((b) => b.name === name)!);
  return maxJointError(sampleClipPositions(skeleton.bones[0], clip, bones, frames, fps), joints);
}

describe.each([['T-pose rest', tPoseSpec()], ['HumanML3D arms-down rest', armsDownSpec()]])('real walk, %s', (_, spec) => {
  const skeleton = checkMotionSpec(spec);

  it('solver FK reproduces the joints within 1 mm', () => {
    const solved = solveMotion(skeleton, walk, fixture.frames, fixture.fps);
    expect(maxJointError(forwardKinematics(skeleton, solved), walk)).toBeLessThan(1e-3);
  });

  it('BVH read back by BVHLoader reproduces the joints within 1 mm', () => {
    expect(bvhRoundTrip(walk, fixture.frames, fixture.fps, spec)).toBeLessThan(1e-3);
  });
});

describe('real walk, cleaned up', () => {
  it('rotation-only BVH read by BVHLoader with its default settings reproduces the joints within 1 mm', () => {
    const cleaned = Float32Array.from(cleanupMotion(walk, fixture.frames));
    const text = exportBVH(cleaned, fixture.frames, fixture.fps, tPoseSpec(), { rotationOnly: true });
    const { skeleton, clip } = new BVHLoader().parse(text);
    const bones = SMPL_NAMES.map((name) => skeleton.bones.find((b) => b.name === name)!);
    const got = sampleClipPositions(skeleton.bones[0], clip, bones, fixture.frames, fixture.fps);
    expect(maxJointError(got, cleaned)).toBeLessThan(1e-5);
  });
});

describe.skipIf(!existsSync(CORPUS))('corpus sample', () => {
  const files = existsSync(CORPUS) ? readdirSync(CORPUS).filter((f) => f.endsWith('.npy')).sort() : [];
  const picked = Array.from({ length: Math.min(CORPUS_SAMPLE, files.length) },
    (_, i) => files[Math.floor((i * files.length) / CORPUS_SAMPLE)]);

  it.each(picked)('%s: solver and BVH reproduce the joints within 1 mm', (file) => {
    const { shape, data } = readNpyFloat32(join(CORPUS, file));
    expect(shape.slice(1)).toEqual([22, 3]);
    const skeleton = checkMotionSpec(armsDownSpec());
    const solved = solveMotion(skeleton, data, shape[0], 20);
    expect(maxJointError(forwardKinematics(skeleton, solved), data)).toBeLessThan(1e-3);
    expect(bvhRoundTrip(data, shape[0], 20, armsDownSpec())).toBeLessThan(1e-3);
  });
});
