/** Step 4a of the clean-up (python/mlct/inference/cleanup.py "4. contacts and planting"): when
 * each foot is on the floor. */
import { type CleanupConfig, DEFAULT_CLEANUP, percentileInPlace, STRIDE } from './shared';

/** m/s in the floor plane of joint `joint`'s track: central differences, one-sided at the ends. */
export function horizontalSpeed(x: Float64Array, frames: number, joint: number, fps: number): Float64Array {
  const speed = new Float64Array(frames);
  if (frames < 2) return speed;
  for (let t = 0; t < frames; t++) {
    const a = (t > 0 ? t - 1 : 0) * STRIDE + joint * 3;
    const b = (t < frames - 1 ? t + 1 : frames - 1) * STRIDE + joint * 3;
    const span = t === 0 || t === frames - 1 ? 1 : 2;
    const dx = (x[b] - x[a]) / span;
    const dz = (x[b + 2] - x[a + 2]) / span;
    speed[t] = Math.sqrt(dx * dx + dz * dz) * fps;
  }
  return speed;
}

/** The foot's stance height: a percentile of its heights, capped (a motion in the air has none). */
export function stanceHeight(heights: Float64Array, config: CleanupConfig = DEFAULT_CLEANUP): number {
  const p = percentileInPlace(heights.slice(), config.stancePercentile);
  return p < config.stanceMaxM ? p : config.stanceMaxM;
}

/** [start, end) of every run of 1. */
export function contactRuns(contact: Uint8Array): [number, number][] {
  const runs: [number, number][] = [];
  let start = -1;
  for (let t = 0; t <= contact.length; t++) {
    const on = t < contact.length && contact[t] === 1; // a contact at the last frame ends after it
    if (on && start < 0) start = t;
    else if (!on && start >= 0) {
      runs.push([start, t]);
      start = -1;
    }
  }
  return runs;
}

/** 1 where joint `ankle` is in contact: height above the floor and the foot's stance decides (a
 * sliding foot is fast), with hysteresis, a loose speed bound and a minimum length. `given`
 * (frames x 2, left and right per frame) replaces what was detected where it is 0 or 1 (-1:
 * detect), before short runs are dropped: a timeline's windows (timeline.ts windowContacts). */
export function detectContacts(
  x: Float64Array, frames: number, ankle: number, config: CleanupConfig = DEFAULT_CLEANUP,
  given: Int8Array | null = null, side = 0,
): Uint8Array {
  const heights = new Float64Array(frames);
  for (let t = 0, i = ankle * 3 + 1; t < frames; t++, i += STRIDE) heights[t] = x[i];
  const stance = stanceHeight(heights, config);
  const speed = horizontalSpeed(x, frames, ankle, config.fps);
  const contact = new Uint8Array(frames);
  let on = false;
  for (let t = 0; t < frames; t++) {
    const height = heights[t] - stance;
    on = on
      ? height <= config.exitHeightM && speed[t] <= config.exitSpeedMS
      : height <= config.enterHeightM && speed[t] <= config.enterSpeedMS;
    contact[t] = on ? 1 : 0;
  }
  if (given !== null) {
    for (let t = 0; t < frames; t++) {
      const g = given[2 * t + side] as number;
      if (g >= 0) contact[t] = g > 0 ? 1 : 0;
    }
  }
  for (const [start, end] of contactRuns(contact)) {
    if (end - start < config.minContactFrames) contact.fill(0, start, end);
  }
  return contact;
}
