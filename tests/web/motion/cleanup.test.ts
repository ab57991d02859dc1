/**
 * The browser's clean-up is Python's: tests/vectors/cleanup.json (python -m
 * mlct_export.make_vectors) holds generated motions and edge cases with mlct.inference.cleanup's output, which
 * web/src/motion/cleanup.ts must reproduce within 1e-6 m; plus the guarantees on its own.
 */
import { readFileSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { describe, expect, it } from 'vitest';
import {
  boneLengths, cleanupMotion, DEFAULT_CLEANUP, followFeet, imposeLengths, lift, NUM_JOINTS, PARENTS, plantFeet,
  removeJitter, twoBoneIK,
} from '../../../web/src/motion/cleanup';

interface Case { name: string; frames: number; joints: number[]; cleaned: number[]; contacts: number[][] }
const HERE = dirname(fileURLToPath(import.meta.url));
const vector = JSON.parse(readFileSync(join(HERE, '../../vectors/cleanup.json'), 'utf8')) as {
  config: Record<string, unknown>; tolerance_m: number; cases: Case[];
};

/** Python's snake_case config against the TS defaults, key by key. */
const PY_KEYS: Record<string, keyof typeof DEFAULT_CLEANUP> = {
  fps: 'fps', jitter_rms_m: 'jitterRmsM', lift_window: 'liftWindow', stance_percentile: 'stancePercentile',
  stance_max_m: 'stanceMaxM', enter_height_m: 'enterHeightM', exit_height_m: 'exitHeightM',
  enter_speed_m_s: 'enterSpeedMS', exit_speed_m_s: 'exitSpeedMS', min_contact_frames: 'minContactFrames',
  blend_frames: 'blendFrames', soft_reach_m: 'softReachM', follow_share: 'followShare',
  follow_window: 'followWindow',
};

function maxDiff(a: ArrayLike<number>, b: ArrayLike<number>): number {
  expect(a.length).toBe(b.length);
  let worst = 0;
  for (let i = 0; i < a.length; i++) worst = Math.max(worst, Math.abs(a[i] - b[i]));
  return worst;
}

describe('cleanupMotion against python/mlct/cleanup.py', () => {
  it('uses the same constants', () => {
    expect(Object.keys(vector.config).sort()).toEqual(Object.keys(PY_KEYS).sort());
    for (const [py, ts] of Object.entries(PY_KEYS)) expect(DEFAULT_CLEANUP[ts]).toEqual(vector.config[py]);
  });

  it('holds the walk, run, wave, kick and edge cases', () => {
    expect(vector.cases.map((c) => c.name)).toEqual(
      ['walk', 'run', 'wave', 'kick', 'one_frame', 'in_air', 'both_planted'],
    );
  });

  for (const c of vector.cases) {
    it(`reproduces ${c.name} (${c.frames} frames) within 1e-6 m, planting where Python plants`, () => {
      expect(maxDiff(cleanupMotion(c.joints, c.frames), c.cleaned)).toBeLessThan(vector.tolerance_m);
      expect(plantedContacts(c).map((side) => side.map(Number))).toEqual(c.contacts);
    });
  }
});

/** cleanupMotion's stages up to planting, for the contacts it keeps to itself. */
function plantedContacts(c: Case): boolean[][] {
  const smooth = removeJitter(Float64Array.from(c.joints), c.frames);
  const lengths = boneLengths(smooth, c.frames);
  const lifted = lift(imposeLengths(smooth, c.frames, lengths), c.frames);
  return plantFeet(followFeet(lifted, c.frames), c.frames).contacts;
}

describe('cleanupMotion guarantees', () => {
  const walk = vector.cases.find((c) => c.name === 'walk')!;

  it('keeps every bone at one length and no joint below the floor', () => {
    const out = cleanupMotion(walk.joints, walk.frames);
    for (let j = 1; j < NUM_JOINTS; j++) {
      let lo = Infinity;
      let hi = -Infinity;
      for (let t = 0; t < walk.frames; t++) {
        const a = (t * NUM_JOINTS + j) * 3;
        const b = (t * NUM_JOINTS + PARENTS[j]) * 3;
        const len = Math.hypot(out[a] - out[b], out[a + 1] - out[b + 1], out[a + 2] - out[b + 2]);
        lo = Math.min(lo, len);
        hi = Math.max(hi, len);
      }
      expect(hi - lo).toBeLessThan(1e-9);
    }
    for (let i = 1; i < out.length; i += 3) expect(out[i]).toBeGreaterThanOrEqual(0);
  });

  it('IK puts the ankle on a reachable target and extends the leg fully towards a far one', () => {
    const hip: [number, number, number] = [0, 1, 0];
    const knee: [number, number, number] = [0, 0.55, 0.05];
    const ankle: [number, number, number] = [0, 0.1, 0];
    const left: [number, number, number] = [1, 0, 0];
    const l1 = Math.hypot(0.45, 0.05);
    const l2 = Math.hypot(0.45, 0.05);
    const [k, a] = twoBoneIK(hip, knee, ankle, [0.1, 0.2, 0.2], left);
    expect(maxDiff(a, [0.1, 0.2, 0.2])).toBeLessThan(1e-12);
    expect(Math.hypot(k[0] - hip[0], k[1] - hip[1], k[2] - hip[2])).toBeCloseTo(l1, 12);
    expect(Math.hypot(a[0] - k[0], a[1] - k[1], a[2] - k[2])).toBeCloseTo(l2, 12);
    const [, far] = twoBoneIK(hip, knee, ankle, [0, -2, 0], left);
    expect(maxDiff(far, [0, 1 - l1 - l2, 0])).toBeLessThan(1e-12);
  });

  it('holds a body gliding over its planted feet in place and keeps its pose', () => {
    const glide = vector.cases.find((c) => c.name === 'both_planted')!;
    const x = Float64Array.from(glide.joints);
    const out = followFeet(x, glide.frames);
    const last = (glide.frames - 1) * NUM_JOINTS * 3;
    expect(x[last] - x[0]).toBeCloseTo(0.2 * (glide.frames - 1) / DEFAULT_CLEANUP.fps, 4); // it glided 23 frames
    expect(Math.abs(out[last] - out[0])).toBeLessThan(1e-4); // and now stays over its feet
    for (let t = 0; t < glide.frames; t++) {
      const o = t * NUM_JOINTS * 3;
      for (let i = 0; i < NUM_JOINTS * 3; i++) {
        expect(Math.abs((out[o + i] - out[o + i % 3]) - (x[o + i] - x[o + i % 3]))).toBeLessThan(1e-12);
      }
    }
  });

  it('refuses joints of the wrong size in one line', () => {
    expect(() => cleanupMotion(new Float64Array(65), 1)).toThrow(
      'clean-up wants 1 frames x 22 joints x 3 values, got 65 values',
    );
  });
});
