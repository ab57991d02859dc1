/**
 * The page's warm-up of the clean-up (web/src/motion/cleanupWarmUp.ts): its synthetic walk gives
 * every stage work (planted feet on both legs, a lift), it runs the clean-ups it is asked for one
 * per scheduled slot, and a clean-up after it gives what one before it gives.
 */
import { readFileSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { describe, expect, it } from 'vitest';
import {
  boneLengths, cleanupMotion, floorLift, followFeet, imposeLengths, lift, NUM_JOINTS, plantFeet, removeJitter,
} from '../../../web/src/motion/cleanup';
import { warmUpCleanup, warmUpWalk } from '../../../web/src/motion/cleanupWarmUp';

const HERE = dirname(fileURLToPath(import.meta.url));
const vector = JSON.parse(readFileSync(join(HERE, '../../vectors/cleanup.json'), 'utf8')) as {
  cases: { name: string; frames: number; joints: number[] }[];
};

describe('warmUpCleanup', () => {
  it('walks with both feet planted in turn and dips below the floor', () => {
    const walk = warmUpWalk();
    const frames = walk.length / (NUM_JOINTS * 3);
    expect(frames).toBe(40);
    const smooth = removeJitter(new Float64Array(walk), frames);
    const fitted = imposeLengths(smooth, frames, boneLengths(smooth, frames));
    expect(Math.max(...floorLift(fitted, frames))).toBeGreaterThan(0);
    const { contacts } = plantFeet(followFeet(lift(fitted, frames), frames), frames);
    for (const side of contacts) {
      expect(side.filter(Boolean).length).toBeGreaterThanOrEqual(5);
      expect(side.filter((c) => !c).length).toBeGreaterThanOrEqual(5);
    }
  });

  it('runs one clean-up per scheduled task, then resolves; the clean-up gives the same after it', async () => {
    const walk = vector.cases.find((c) => c.name === 'walk')!;
    const before = cleanupMotion(walk.joints, walk.frames);
    const slots: (() => void)[] = [];
    let resolved = false;
    const done = warmUpCleanup(4, (run) => slots.push(run)).then(() => (resolved = true));
    let ran = 0;
    while (slots.length > 0) {
      (slots.shift() as () => void)();
      ran += 1;
    }
    await done;
    expect([ran, resolved]).toEqual([4, true]);
    expect(Array.from(cleanupMotion(walk.joints, walk.frames))).toEqual(Array.from(before));
  });
});
