/** Step 3 of the clean-up (python/mlct/inference/cleanup.py "3. lift"): the body raised above
 * the floor, smoothly over frames. */
import { type CleanupConfig, DEFAULT_CLEANUP, STRIDE, windowMean } from './shared';

/** The running max of x over w frames each side. */
function windowMax(x: Float64Array, w: number): Float64Array {
  const out = new Float64Array(x.length);
  for (let i = 0; i < x.length; i++) {
    const lo = i - w > 0 ? i - w : 0;
    const hi = i + w + 1 < x.length ? i + w + 1 : x.length;
    let m = -Infinity;
    for (let k = lo; k < hi; k++) if (x[k] > m) m = x[k];
    out[i] = m;
  }
  return out;
}

/** Metres to raise each frame: a box average of a running max of the needed lift (no steps). */
export function floorLift(x: Float64Array, frames: number, config: CleanupConfig = DEFAULT_CLEANUP): Float64Array {
  const need = new Float64Array(frames);
  let any = false;
  for (let t = 0, o = 1; t < frames; t++, o += STRIDE) {
    let lowest = Infinity;
    for (let i = o, end = o + STRIDE; i < end; i += 3) if (x[i] < lowest) lowest = x[i];
    if (lowest < 0) {
      need[t] = -lowest;
      any = true;
    }
  }
  if (!any) return need;
  return windowMean(windowMax(need, config.liftWindow), config.liftWindow);
}

export function lift(x: Float64Array, frames: number, config: CleanupConfig = DEFAULT_CLEANUP): Float64Array {
  const up = floorLift(x, frames, config);
  const out = x.slice();
  // after the lift only rounding (y + -y = -1e-17) leaves a joint below the floor: set it on it
  for (let t = 0, o = 1; t < frames; t++, o += STRIDE) {
    const u = up[t];
    for (let i = o, end = o + STRIDE; i < end; i += 3) {
      const y = x[i] + u;
      out[i] = y > 0 ? y : 0;
    }
  }
  return out;
}
