/**
 * Contact-aware clean-up of generated joints: the TypeScript twin of python/mlct/inference/cleanup.py
 * (docs/CLEANUP.md). Joints are flat (T * 22 * 3) metres, SMPL order, Y up, floor at y = 0;
 * everything runs in float64 and tests/vectors/cleanup.json holds both languages to 1e-6 m.
 * Steps: jitter above ~5 Hz scaled down to real motion's level, bone lengths fitted (medians),
 * body lifted above the floor, the whole body moved back by the stance feet's slide (the path
 * follows the steps), ankles planted by two-bone leg IK while in contact, lengths and lift
 * imposed again.
 *
 * One module per step, in docs/CLEANUP.md's order: cleanup/jitter.ts, cleanup/skeleton.ts (bone
 * lengths), cleanup/lift.ts, cleanup/contacts.ts and cleanup/planting.ts (follow and plant), on
 * what cleanup/shared.ts holds; this module checks the input and runs them in turn.
 */
import { contactRuns, detectContacts, horizontalSpeed, stanceHeight } from './cleanup/contacts';
import { removeJitter, savgol } from './cleanup/jitter';
import { floorLift, lift } from './cleanup/lift';
import { followFeet, followOffsets, plantFeet, plantTargets, twoBoneIK } from './cleanup/planting';
import { type CleanupConfig, DEFAULT_CLEANUP, LEGS, NUM_JOINTS, PARENTS, STRIDE, type Vec3 } from './cleanup/shared';
import { boneLengths, imposeLengths } from './cleanup/skeleton';

export {
  boneLengths, contactRuns, DEFAULT_CLEANUP, detectContacts, floorLift, followFeet, followOffsets, horizontalSpeed, imposeLengths,
  LEGS, lift, NUM_JOINTS, PARENTS, plantFeet, plantTargets, removeJitter, savgol, stanceHeight, twoBoneIK,
};
export type { CleanupConfig, Vec3 };

/** The joints as float64 (a copy), or an Error naming what is wrong with them. */
export function checkJoints(joints: ArrayLike<number>, frames: number): Float64Array {
  if (!Number.isInteger(frames) || frames < 1 || joints.length !== frames * STRIDE) {
    throw new Error(`clean-up wants ${frames} frames x ${NUM_JOINTS} joints x 3 values, got ${joints.length} values`);
  }
  const x = new Float64Array(joints as ArrayLike<number>);
  // v - v is 0 for every finite v, NaN for NaN and infinities
  let probe = 0;
  for (let i = 0; i < x.length; i++) probe += x[i] - x[i];
  if (probe !== 0) throw new Error('clean-up: the joints hold NaN or infinite values');
  return x;
}

/** The contacts a caller knows, checked: frames x 2 values of -1, 0 or 1 (or null). */
export function checkGiven(given: Int8Array | null, frames: number): Int8Array | null {
  if (given === null) return null;
  if (given.length !== frames * 2 || given.some((g) => g < -1 || g > 1)) {
    throw new Error(`clean-up: given contacts must be ${frames} frames x 2 values of -1, 0 or 1, got ${given.length} values`);
  }
  return given;
}

/** The clean-up of docs/CLEANUP.md: (frames * 22 * 3) joints in, a new float64 array out.
 * `given`: the feet's contacts where they are known, per frame left then right, 0 or 1 (-1: detect
 * them), as a timeline's windows have them (timeline.ts windowContacts); null detects everywhere. */
export function cleanupMotion(
  joints: ArrayLike<number>, frames: number, config: CleanupConfig = DEFAULT_CLEANUP, given: Int8Array | null = null,
): Float64Array {
  const smooth = removeJitter(checkJoints(joints, frames), frames, config);
  const known = checkGiven(given, frames);
  const lengths = boneLengths(smooth, frames);
  const lifted = lift(imposeLengths(smooth, frames, lengths), frames, config);
  const { joints: planted } = plantFeet(followFeet(lifted, frames, config, known), frames, config, known);
  return lift(imposeLengths(planted, frames, lengths), frames, config);
}
