/**
 * The browser's timeline join is Python's: tests/vectors/timeline.json (python -m
 * mlct_export.make_vectors) holds three generated segments and
 * mlct.inference.timeline's joined motion, which web/src/motion/timeline.ts must reproduce within
 * 1e-6 m, with the feet's contacts in the windows and the clean-up told them; plus the join's
 * guarantees on synthetic motions.
 */
import { readFileSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { describe, expect, it } from 'vitest';
import { cleanupMotion, DEFAULT_CLEANUP } from '../../../web/src/motion/cleanup';
import { generationSeconds, heading, joinSegments, timelineProblem, transitionFrames, windowContacts } from '../../../web/src/motion/timeline';

const HERE = dirname(fileURLToPath(import.meta.url));
const vector = JSON.parse(readFileSync(join(HERE, '../../vectors/timeline.json'), 'utf8')) as {
  window: number; tolerance_m: number;
  segments: { frames: number; joints: number[] }[];
  joined: { frames: number; starts: number[]; joints: number[]; window_contacts: number[][]; cleaned: number[] };
};
const STRIDE = 66;

/** A T-pose walking along +z at `speed` m/frame, facing +z; hips and shoulders along x. */
function walker(frames: number, speed: number, turn = 0): Float64Array {
  const out = new Float64Array(frames * STRIDE);
  for (let t = 0; t < frames; t++) {
    for (let j = 0; j < 22; j++) {
      const side = j === 1 || j === 16 ? 0.2 : j === 2 || j === 17 ? -0.2 : 0;
      const x = side * Math.cos(turn);
      const z = -side * Math.sin(turn) + t * speed;
      out.set([x, 0.9 + j * 0.01, z], t * STRIDE + j * 3);
    }
  }
  return out;
}

describe('timeline join (shared vector)', () => {
  it('reproduces Python within the vector tolerance', () => {
    const parts = vector.segments.map((s) => ({ joints: s.joints, frames: s.frames }));
    const joined = joinSegments(parts, vector.window);
    expect(joined.frames).toBe(vector.joined.frames);
    expect(joined.starts).toEqual(vector.joined.starts);
    let worst = 0;
    for (let i = 0; i < joined.joints.length; i++) worst = Math.max(worst, Math.abs((joined.joints[i] as number) - (vector.joined.joints[i] as number)));
    expect(worst).toBeLessThan(vector.tolerance_m);
  });

  it('tells the clean-up the feet Python plants in the windows, and cleans as Python does', () => {
    const parts = vector.segments.map((s) => ({ joints: s.joints, frames: s.frames }));
    const joined = joinSegments(parts, vector.window);
    const [left, right] = vector.joined.window_contacts as [number[], number[]];
    expect(Array.from(joined.contacts)).toEqual(left.flatMap((l, t) => [l, right[t] as number]));
    // the windows hold contacts (one planted foot at least), the frames outside are left to detection
    expect(left.some((c) => c === 1) || right.some((c) => c === 1)).toBe(true);
    expect(left.filter((c) => c >= 0).length).toBe(vector.window * (parts.length - 1));
    const cleaned = cleanupMotion(joined.joints, joined.frames, DEFAULT_CLEANUP, joined.contacts);
    let worst = 0;
    for (let i = 0; i < cleaned.length; i++) worst = Math.max(worst, Math.abs((cleaned[i] as number) - (vector.joined.cleaned[i] as number)));
    expect(worst).toBeLessThan(vector.tolerance_m);
  });

  it('marks no window in a timeline of one segment', () => {
    const only = vector.segments[0] as { frames: number; joints: number[] };
    expect(Array.from(windowContacts([only], [0], vector.window)).every((c) => c === -1)).toBe(true);
  });

  it('refuses given contacts of the wrong size in one line', () => {
    const only = vector.segments[0] as { frames: number; joints: number[] };
    expect(() => cleanupMotion(only.joints, only.frames, DEFAULT_CLEANUP, new Int8Array(3))).toThrow(
      `clean-up: given contacts must be ${only.frames} frames x 2 values of -1, 0 or 1, got 3 values`,
    );
  });
});

describe('timeline join (guarantees)', () => {
  it('keeps the first segment and adds each later one minus the window', () => {
    const a = walker(30, 0.05);
    const b = walker(25, 0.05);
    const joined = joinSegments([{ joints: a, frames: 30 }, { joints: b, frames: 25 }], 10);
    expect(joined.frames).toBe(45);
    expect(joined.starts).toEqual([0, 20]);
    expect(Array.from(joined.joints.subarray(0, 20 * STRIDE))).toEqual(Array.from(a.subarray(0, 20 * STRIDE)));
  });

  it('continues a straight walk at constant speed: no root jump at the join', () => {
    const joined = joinSegments([{ joints: walker(30, 0.05), frames: 30 }, { joints: walker(30, 0.05), frames: 30 }], 10);
    for (let t = 1; t < joined.frames; t++) {
      expect(joined.joints[t * STRIDE + 2]! - joined.joints[(t - 1) * STRIDE + 2]!).toBeCloseTo(0.05, 12);
      expect(joined.joints[t * STRIDE]).toBeCloseTo(0, 12);
    }
  });

  it('turns a segment that faces elsewhere so the heading continues', () => {
    const turned = walker(30, 0, Math.PI / 2);
    expect(heading(turned, 0)).toBeCloseTo(Math.PI / 2, 12);
    const joined = joinSegments([{ joints: walker(30, 0.05), frames: 30 }, { joints: turned, frames: 30 }], 10);
    expect(heading(joined.joints, joined.frames - 1)).toBeCloseTo(heading(joined.joints, 0), 12);
  });

  it('refuses a window longer than a segment and malformed input', () => {
    expect(() => joinSegments([{ joints: walker(8, 0), frames: 8 }, { joints: walker(30, 0), frames: 30 }], 10)).toThrow('a segment of 8 frames cannot overlap 10 frames');
    expect(() => joinSegments([{ joints: new Float64Array(10), frames: 2 }], 10)).toThrow('a segment of 2 frames holds 10 values, not 132');
    expect(() => joinSegments([], 10)).toThrow('nothing to join: no segments');
  });
});

describe('timeline plan', () => {
  it('generates all but the last segment a window longer, capped at 9.8 s', () => {
    expect(transitionFrames()).toBe(15);
    expect(generationSeconds([2, 9.8, 9, 3])).toEqual([2.75, 9.8, 9.75, 3]);
  });
  it('names the segment out of range and the total over 60 s', () => {
    expect(timelineProblem([2, 0.5])).toBe('Segment 2 lasts 0.5 s; each segment must last 1 to 9.8 s.');
    expect(timelineProblem(Array(7).fill(9))).toBe('The timeline lasts 63.0 s; at most 60 s: shorten or remove a segment.');
    expect(timelineProblem([])).toBe('The timeline has no segments: add one.');
    expect(timelineProblem([9.8, 9.8, 9.8, 9.8, 9.8, 9.8])).toBeNull();
  });
});
