/** Step 2 of the clean-up (python/mlct/inference/cleanup.py "2. fitted skeleton"): the median
 * bone lengths, and the joints re-placed at them. */
import { medianInPlace, NUM_JOINTS, PARENTS, STRIDE } from './shared';

/** Median length of each joint's bone over the motion (root: 0). */
export function boneLengths(x: Float64Array, frames: number): Float64Array {
  const lengths = new Float64Array(NUM_JOINTS);
  const values = new Float64Array(frames);
  for (let j = 1; j < NUM_JOINTS; j++) {
    const a0 = j * 3;
    const b0 = (PARENTS[j] as number) * 3;
    for (let t = 0, o = 0; t < frames; t++, o += STRIDE) {
      const dx = x[o + a0] - x[o + b0];
      const dy = x[o + a0 + 1] - x[o + b0 + 1];
      const dz = x[o + a0 + 2] - x[o + b0 + 2];
      values[t] = Math.sqrt(dx * dx + dy * dy + dz * dz);
    }
    lengths[j] = medianInPlace(values);
  }
  return lengths;
}

/** Each joint re-placed at its bone's length along its parent->joint direction, parents first;
 * a bone of zero length keeps its joint on the parent. */
export function imposeLengths(x: Float64Array, frames: number, lengths: Float64Array): Float64Array {
  const out = x.slice();
  for (let o = 0, end = frames * STRIDE; o < end; o += STRIDE) {
    for (let j = 1; j < NUM_JOINTS; j++) {
      const a = o + j * 3;
      const b = o + (PARENTS[j] as number) * 3;
      const dx = x[a] - x[b];
      const dy = x[a + 1] - x[b + 1];
      const dz = x[a + 2] - x[b + 2];
      const n = Math.sqrt(dx * dx + dy * dy + dz * dz);
      const s = n > 0 ? lengths[j] / n : 0;
      out[a] = out[b] + dx * s;
      out[a + 1] = out[b + 1] + dy * s;
      out[a + 2] = out[b + 2] + dz * s;
    }
  }
  return out;
}
