/**
 * What every step of the clean-up (cleanup.ts) shares: the skeleton's layout, the configuration,
 * numpy's statistics as python/mlct/inference/cleanup.py uses them, and the box average.
 */

export const PARENTS: readonly number[] = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19];
/** (hip, knee, ankle, toe), left then right. */
export const LEGS: readonly (readonly [number, number, number, number])[] = [[1, 4, 7, 10], [2, 5, 8, 11]];
export const HIPS = [1, 2] as const; // the body's left axis, for a leg with no bend to keep
export const NUM_JOINTS = PARENTS.length;
export const STRIDE = NUM_JOINTS * 3;

export interface CleanupConfig {
  readonly fps: number;
  /** Per joint, the median RMS (m) of the band above the Savitzky-Golay fit in real motion. */
  readonly jitterRmsM: readonly number[];
  readonly liftWindow: number;
  readonly stancePercentile: number;
  readonly stanceMaxM: number;
  readonly enterHeightM: number;
  readonly exitHeightM: number;
  readonly enterSpeedMS: number;
  readonly exitSpeedMS: number;
  readonly minContactFrames: number;
  readonly blendFrames: number;
  readonly softReachM: number;
  /** Share of the stance feet's slide the whole body moves back by. */
  readonly followShare: number;
  /** Frames each side of the box average of that per-frame move. */
  readonly followWindow: number;
}

/** The same numbers as CleanupConfig() in python/mlct/inference/cleanup.py (the vectors check it). */
export const DEFAULT_CLEANUP: CleanupConfig = {
  fps: 20,
  jitterRmsM: [
    0.000096, 0.000107, 0.000107, 0.000093, 0.000204, 0.000204, 0.000102, 0.000051,
    0.000051, 0.000112, 0.000035, 0.000035, 0.000113, 0.000113, 0.000113, 0.000113,
    0.000124, 0.000124, 0.000326, 0.000326, 0.000490, 0.000490,
  ],
  liftWindow: 4,
  stancePercentile: 10,
  stanceMaxM: 0.12,
  enterHeightM: 0.025,
  exitHeightM: 0.05,
  enterSpeedMS: 0.8,
  exitSpeedMS: 1.2,
  minContactFrames: 3,
  blendFrames: 3,
  softReachM: 0.05,
  followShare: 1,
  followWindow: 2,
};

export type Vec3 = [number, number, number];

// Every stage works on the flat float64 array with index arithmetic, in loops over all frames and
// no per-frame arrays or closures: the page cleans each motion once, so the first call, which V8
// runs before it has compiled anything, is what counts (bench/physics.md's browser section).

/** numpy's median: the middle value, or the mean of the two middle values (sorts in place). */
export function medianInPlace(values: Float64Array): number {
  values.sort();
  const m = values.length >> 1;
  return values.length % 2 ? values[m] : (values[m - 1] + values[m]) / 2;
}

/** numpy's default (linear) percentile (sorts in place). */
export function percentileInPlace(values: Float64Array, q: number): number {
  values.sort();
  const pos = (q / 100) * (values.length - 1);
  const lo = Math.floor(pos);
  const hi = lo + 1 < values.length ? lo + 1 : values.length - 1;
  return values[lo] + (pos - lo) * (values[hi] - values[lo]);
}

/** The box average of x over w frames each side (numpy's mean: a sum in order, then one division). */
export function windowMean(x: Float64Array, w: number): Float64Array {
  const out = new Float64Array(x.length);
  for (let i = 0; i < x.length; i++) {
    const lo = i - w > 0 ? i - w : 0;
    const hi = i + w + 1 < x.length ? i + w + 1 : x.length;
    let sum = 0;
    for (let k = lo; k < hi; k++) sum += x[k];
    out[i] = sum / (hi - lo);
  }
  return out;
}
