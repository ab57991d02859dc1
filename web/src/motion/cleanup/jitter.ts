/** Step 1 of the clean-up (python/mlct/inference/cleanup.py "1. jitter"): the band above a
 * Savitzky-Golay fit scaled down to real motion's level, per joint. */
import { type CleanupConfig, DEFAULT_CLEANUP, NUM_JOINTS, STRIDE } from './shared';

/** Savitzky-Golay, window 5, cubic (Savitzky & Golay 1964): the least-squares cubic through 5
 * frames at the centre (last row) and, for the first two frames, at frames 0 and 1 of the first
 * window; the last two use those rows on the time-reversed window (scipy's mode "interp"). */
const SAVGOL = [
  [69, 4, -6, 4, -1],
  [4, 54, 24, -16, 4],
  [-6, 24, 34, 24, -6],
].map((row) => row.map((c) => c / 70));

/** Savitzky-Golay (cubic, window 5) over frames: cubic motion passes unchanged, ends included;
 * motions shorter than the window: a copy. `rows`: the centre row last, then the rows of the
 * first frames (the last frames use them on the time-reversed window). */
export function savgol(x: Float64Array, frames: number, rows: readonly (readonly number[])[] = SAVGOL): Float64Array {
  if (frames < 5) return x.slice();
  const out = new Float64Array(x.length);
  const [c0, c1, c2, c3, c4] = rows[2] as readonly number[];
  const S = STRIDE;
  for (let n = 2 * S, end = (frames - 2) * S; n < end; n++) {
    out[n] = c0 * x[n - 2 * S] + c1 * x[n - S] + c2 * x[n] + c3 * x[n + S] + c4 * x[n + 2 * S];
  }
  for (let row = 0; row < 2; row++) {
    const [r0, r1, r2, r3, r4] = rows[row] as readonly number[];
    const head = row * S;
    const tail = (frames - 1 - row) * S;
    const last = (frames - 1) * S;
    for (let i = 0; i < S; i++) {
      out[head + i] = r0 * x[i] + r1 * x[S + i] + r2 * x[2 * S + i] + r3 * x[3 * S + i] + r4 * x[4 * S + i];
      out[tail + i] = r0 * x[last + i] + r1 * x[last - S + i] + r2 * x[last - 2 * S + i] + r3 * x[last - 3 * S + i] + r4 * x[last - 4 * S + i];
    }
  }
  return out;
}

export function removeJitter(x: Float64Array, frames: number, config: CleanupConfig = DEFAULT_CLEANUP): Float64Array {
  const smooth = savgol(x, frames);
  const energy = new Float64Array(NUM_JOINTS);
  for (let o = 0, end = frames * STRIDE; o < end; o += STRIDE) {
    for (let j = 0, i = o; j < NUM_JOINTS; j++, i += 3) {
      const a = x[i] - smooth[i];
      const b = x[i + 1] - smooth[i + 1];
      const c = x[i + 2] - smooth[i + 2];
      energy[j] += a * a + b * b + c * c;
    }
  }
  const keep = new Float64Array(NUM_JOINTS);
  for (let j = 0; j < NUM_JOINTS; j++) {
    const rms = Math.sqrt(energy[j] / (frames * 3));
    const reference = config.jitterRmsM[j] as number;
    keep[j] = rms > reference ? reference / rms : 1;
  }
  const out = new Float64Array(x.length);
  for (let o = 0, end = frames * STRIDE; o < end; o += STRIDE) {
    for (let j = 0, i = o; j < NUM_JOINTS; j++, i += 3) {
      const k = keep[j];
      out[i] = smooth[i] + k * (x[i] - smooth[i]);
      out[i + 1] = smooth[i + 1] + k * (x[i + 1] - smooth[i + 1]);
      out[i + 2] = smooth[i + 2] + k * (x[i + 2] - smooth[i + 2]);
    }
  }
  return out;
}
