/**
 * Python and the browser write the same files: tests/vectors/motion_export.json holds a
 * generated motion with the BVH channels and glTF node transforms that mlct.motion_io
 * writes for it (export/mlct_export/make_vectors.py); the web exporters must produce the same numbers.
 * It also holds the motion cleaned up with its rotation-only BVH text, which the browser must
 * write byte for byte and three.js's BVHLoader, as it comes, must read back onto the joints.
 */
import { readFileSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { BVHLoader } from 'three/examples/jsm/loaders/BVHLoader.js';
import { describe, expect, it } from 'vitest';
import { exportBVH } from '../../../web/src/export/bvh';
import { exportGLB } from '../../../web/src/export/glb';
import { buildAnimationClip } from '../../../web/src/render/animationClip';
import { bindOffsets } from '../../../web/src/render/bindPose';
import { solveMotion } from '../../../web/src/render/boneSolver';
import { boneNames, buildHumanoid } from '../../../web/src/render/humanoid';
import { checkMotionSpec, type MotionSpec } from '../../../web/src/render/motionSpec';
import { parseBVHNumbers } from './bvhReadBack';
import { floatAccessor, nodeTracks, readGlb } from './glbReadBack';
import { installFileReader } from './nodeFileReader';
import { sampleClipPositions } from '../render/helpers/sampleClip';

const HERE = dirname(fileURLToPath(import.meta.url));
const vector = JSON.parse(readFileSync(join(HERE, '../../vectors/motion_export.json'), 'utf8')) as {
  fps: number; frames: number; joint_names: string[]; parents: number[]; rest_pose: number[]; joints: number[];
  bvh: { order: string[]; offsets: number[]; end_sites: Record<string, number[]>; channels: string; motion: number[] };
  gltf: { rest_translation: number[]; rest_rotation: number[]; translation: number[]; rotation: number[]; inverse_bind: number[] };
  rotation_only: { frames: number; joints: number[]; text: string };
};
const { fps, frames, joint_names: names } = vector;
const J = names.length;
const spec: MotionSpec = {
  jointNames: names, parents: vector.parents, fps,
  restPose: names.map((_, j) => vector.rest_pose.slice(j * 3, j * 3 + 3)),
};
const joints = Float64Array.from(vector.joints);

/** Float32 solver state against Python's float64: micrometres. */
const METRES = 5e-6;
const DEGREES = 2e-3;
const QUATERNION = 2e-5;

function maxDiff(a: ArrayLike<number>, b: ArrayLike<number>): number {
  expect(a.length).toBe(b.length);
  let worst = 0;
  for (let i = 0; i < a.length; i++) worst = Math.max(worst, Math.abs(a[i] - b[i]));
  return worst;
}

/** Largest component difference of quaternions, q and -q being one rotation. */
function maxQuaternionDiff(a: ArrayLike<number>, b: ArrayLike<number>): number {
  expect(a.length).toBe(b.length);
  let worst = 0;
  for (let i = 0; i < a.length; i += 4) {
    const dot = a[i] * b[i] + a[i + 1] * b[i + 1] + a[i + 2] * b[i + 2] + a[i + 3] * b[i + 3];
    const sign = dot < 0 ? -1 : 1;
    for (let k = 0; k < 4; k++) worst = Math.max(worst, Math.abs(a[i + k] - sign * b[i + k]));
  }
  return worst;
}

describe('exportBVH against the Python vector', () => {
  const bvh = parseBVHNumbers(exportBVH(joints, frames, fps, spec));

  it('writes the same hierarchy, offsets and end sites', () => {
    expect(bvh.names).toEqual(vector.bvh.order);
    names.forEach((name, j) => {
      expect(bvh.channels.get(name)).toEqual(vector.bvh.channels.split(' '));
      expect(maxDiff(bvh.offsets.get(name)!, vector.bvh.offsets.slice(j * 3, j * 3 + 3))).toBeLessThan(METRES);
    });
    expect([...bvh.endSites.keys()].sort()).toEqual(Object.keys(vector.bvh.end_sites).sort());
    for (const [name, offset] of bvh.endSites) expect(maxDiff(offset, vector.bvh.end_sites[name])).toBeLessThan(METRES);
  });

  it('writes the same channel values at every frame', () => {
    expect(bvh.frames).toBe(frames);
    expect(bvh.frameTime).toBeCloseTo(1 / fps, 8);
    let metres = 0;
    let degrees = 0;
    bvh.motion.forEach((row, f) => {
      expect(row).toHaveLength(6 * J);
      row.forEach((value, k) => {
        const want = vector.bvh.motion[f * 6 * J + k];
        if (k % 6 < 3) metres = Math.max(metres, Math.abs(value - want));
        else degrees = Math.max(degrees, Math.abs(((value - want + 540) % 360) - 180)); // angles modulo 360
      });
    });
    expect(metres).toBeLessThan(METRES);
    expect(degrees).toBeLessThan(DEGREES);
  });
});

describe('exportGLB against the Python vector', async () => {
  installFileReader();
  const skeleton = checkMotionSpec(spec);
  const solved = solveMotion(skeleton, joints, frames, fps);
  const humanoid = buildHumanoid(skeleton, bindOffsets(skeleton, solved));
  const clip = buildAnimationClip(solved, boneNames(skeleton));
  const glb = readGlb(await exportGLB({ getSkinnedMesh: () => humanoid.mesh, getAnimationClip: () => clip }));
  const tracks = nodeTracks(glb, names);

  it('writes the same rest transforms and inverse bind matrices', () => {
    tracks.forEach((t, j) => {
      expect(maxDiff(t.restTranslation, vector.gltf.rest_translation.slice(j * 3, j * 3 + 3))).toBeLessThan(METRES);
      expect(maxQuaternionDiff(t.restRotation, vector.gltf.rest_rotation.slice(j * 4, j * 4 + 4))).toBeLessThan(QUATERNION);
      expect(t.node.scale ?? [1, 1, 1]).toEqual([1, 1, 1]);
    });
    const skin = glb.json.skins[0];
    const ibm = floatAccessor(glb, skin.inverseBindMatrices);
    tracks.forEach((t, j) => {
      const slot = skin.joints.indexOf(t.index);
      const columnMajor = ibm.slice(slot * 16, slot * 16 + 16);
      const rowMajor = Array.from({ length: 16 }, (_, k) => columnMajor[(k % 4) * 4 + Math.floor(k / 4)]);
      expect(maxDiff(rowMajor, vector.gltf.inverse_bind.slice(j * 16, j * 16 + 16))).toBeLessThan(METRES);
    });
  });

  it('writes the same node translation and rotation at every frame', () => {
    const perFrame = (flat: number[], j: number, width: number) =>
      Array.from({ length: frames }, (_, f) => flat.slice((f * J + j) * width, (f * J + j + 1) * width)).flat();
    tracks.forEach((t, j) => {
      expect(t.translation).not.toBeNull();
      expect(t.rotation).not.toBeNull();
      expect(maxDiff(t.translation!, perFrame(vector.gltf.translation, j, 3))).toBeLessThan(METRES);
      expect(maxQuaternionDiff(t.rotation!, perFrame(vector.gltf.rotation, j, 4))).toBeLessThan(QUATERNION);
    });
  });
});

describe('rotation-only BVH of the cleaned motion', () => {
  const cleaned = vector.rotation_only;
  const cleanedJoints = Float64Array.from(cleaned.joints);

  it('is the Python file byte for byte', () => {
    expect(exportBVH(cleanedJoints, cleaned.frames, fps, spec, { rotationOnly: true })).toBe(cleaned.text);
  });

  it('read by three.js\'s BVHLoader with its default settings, is the joints within 1 mm', () => {
    const { skeleton, clip } = new BVHLoader().parse(cleaned.text);
    const byName = new Map(skeleton.bones.map((b) => [b.name, b]));
    const bones = names.map((name) => byName.get(name)!);
    expect(bones.every(Boolean)).toBe(true);
    const got = sampleClipPositions(skeleton.bones[0], clip, bones, cleaned.frames, fps);
    let worst = 0;
    for (let i = 0; i < got.length; i += 3) {
      worst = Math.max(worst, Math.hypot(got[i] - cleanedJoints[i], got[i + 1] - cleanedJoints[i + 1], got[i + 2] - cleanedJoints[i + 2]));
    }
    expect(worst).toBeLessThan(1e-3);
    expect(worst).toBeLessThan(1e-5); // the file's micrometre precision, not a fit
  });
});
