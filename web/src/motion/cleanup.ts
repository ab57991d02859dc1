/**
 * Contact-aware clean-up of generated joints: the TypeScript twin of python/mlct/inference/cleanup.py
 * (docs/CLEANUP.md). Joints are flat (T * 22 * 3) metres, SMPL order, Y up, floor at y = 0;
 * everything runs in float64 and tests/vectors/cleanup.json holds both languages to 1e-6 m.
 * Steps: jitter above ~5 Hz scaled down to real motion's level, bone lengths fitted (medians),
 * body lifted above the floor, the whole body moved back by the stance feet's slide (the path
 * follows the steps), ankles planted by two-bone leg IK while in contact, lengths and lift
 * imposed again.
 */

export const PARENTS: readonly number[] = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19];
/** (hip, knee, ankle, toe), left then right. */
export const LEGS: readonly (readonly [number, number, number, number])[] = [[1, 4, 7, 10], [2, 5, 8, 11]];
const HIPS = [1, 2] as const; // the body's left axis, for a leg with no bend to keep
export const NUM_JOINTS = PARENTS.length;
const STRIDE = NUM_JOINTS * 3;

/** Savitzky-Golay, window 5, cubic (Savitzky & Golay 1964): the least-squares cubic through 5
 * frames at the centre (last row) and, for the first two frames, at frames 0 and 1 of the first
 * window; the last two use those rows on the time-reversed window (scipy's mode "interp"). */
const SAVGOL = [
  [69, 4, -6, 4, -1],
  [4, 54, 24, -16, 4],
  [-6, 24, 34, 24, -6],
].map((row) => row.map((c) => c / 70));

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
function medianInPlace(values: Float64Array): number {
  values.sort();
  const m = values.length >> 1;
  return values.length % 2 ? values[m] : (values[m - 1] + values[m]) / 2;
}

/** numpy's default (linear) percentile (sorts in place). */
function percentileInPlace(values: Float64Array, q: number): number {
  values.sort();
  const pos = (q / 100) * (values.length - 1);
  const lo = Math.floor(pos);
  const hi = lo + 1 < values.length ? lo + 1 : values.length - 1;
  return values[lo] + (pos - lo) * (values[hi] - values[lo]);
}

// ---------------------------------------------------------------- 1. jitter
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

// ---------------------------------------------------------------- 2. fitted skeleton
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

// ---------------------------------------------------------------- 3. lift
/** The running max, then the box average, of x over w frames each side (numpy's mean: a sum in
 * order, then one division). */
function windowMean(x: Float64Array, w: number): Float64Array {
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

// ---------------------------------------------------------------- 4. contacts and planting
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

/** (x, z) per frame, flat, where the ankle should be: its position at a contact's start during the
 * contact, blended in and out over blendFrames, the ankle's own elsewhere (its height stays). */
export function plantTargets(x: Float64Array, frames: number, ankle: number, contact: Uint8Array, config: CleanupConfig = DEFAULT_CLEANUP): Float64Array {
  const runs = contactRuns(contact);
  const target = new Float64Array(frames * 2);
  const reach = config.blendFrames + 1;
  for (let t = 0, i = ankle * 3; t < frames; t++, i += STRIDE) {
    let bestW = 0;
    let best = 0;
    for (let r = 0; r < runs.length; r++) {
      const run = runs[r] as [number, number];
      const start = run[0];
      const end = run[1];
      const d = t < start ? start - t : t >= end ? t - (end - 1) : 0;
      const w = smoothstep(1 - d / reach); // 1 inside the contact (d = 0)
      if (w > bestW) {
        bestW = w; // the nearest contact wins; on a tie the earlier one
        best = start;
      }
    }
    // with no contact near, bestW is 0 and the target the ankle itself
    const lock = best * STRIDE + ankle * 3;
    target[2 * t] = x[i] + bestW * (x[lock] - x[i]);
    target[2 * t + 1] = x[i + 2] + bestW * (x[lock + 2] - x[i + 2]);
  }
  return target;
}

function smoothstep(x: number): number {
  const c = x < 0 ? 0 : x > 1 ? 1 : x;
  return c * c * (3 - 2 * c);
}

/** The soft reach (soft IK), as a factor on (target - hip): the target pulled towards the hip so
 * the leg nears full extension exponentially over its last `soft` metres instead of snapping
 * straight; only reach beyond the original pose's is softened (1 leaves the target as it is). */
function softScale(
  hx: number, hy: number, hz: number, ax: number, ay: number, az: number, tx: number, ty: number, tz: number,
  reach: number, soft: number,
): number {
  const ox = tx - hx;
  const oy = ty - hy;
  const oz = tz - hz;
  const dist = Math.sqrt(ox * ox + oy * oy + oz * oz);
  const own = Math.sqrt((ax - hx) * (ax - hx) + (ay - hy) * (ay - hy) + (az - hz) * (az - hz));
  const lower = Math.max(reach - soft, own);
  const start = lower < reach ? lower : reach;
  const span = reach - start;
  // computed on every call, used only beyond `start`: V8 compiles both ways before a motion needs them
  const eased = (start + span * (1 - Math.exp(-(dist - start) / (span > 0 ? span : 1)))) / (dist > 0 ? dist : 1);
  return dist <= start || span <= 0 ? 1 : eased;
}

/** twoBoneIK's result: knee then ankle, (x, y, z) each. */
const IK = new Float64Array(6);

/** twoBoneIK on scalars into IK. */
function twoBoneIKInto(
  hx: number, hy: number, hz: number, kx: number, ky: number, kz: number, ax: number, ay: number, az: number,
  tx: number, ty: number, tz: number, lx: number, lz: number,
): void {
  const tdx = kx - hx;
  const tdy = ky - hy;
  const tdz = kz - hz;
  const l1 = Math.sqrt(tdx * tdx + tdy * tdy + tdz * tdz);
  const l2 = Math.sqrt((ax - kx) * (ax - kx) + (ay - ky) * (ay - ky) + (az - kz) * (az - kz));
  let ux = tx - hx;
  let uy = ty - hy;
  let uz = tz - hz;
  let dist = Math.sqrt(ux * ux + uy * uy + uz * uz);
  if (dist > 0) {
    ux /= dist;
    uy /= dist;
    uz /= dist;
  } else {
    ux = ax - hx;
    uy = ay - hy;
    uz = az - hz;
    const n = Math.sqrt(ux * ux + uy * uy + uz * uz);
    if (n > 0) {
      ux /= n;
      uy /= n;
      uz /= n;
    }
  }
  const lo = l1 > l2 ? l1 - l2 : l2 - l1;
  dist = dist < lo ? lo : dist > l1 + l2 ? l1 + l2 : dist;
  const along1 = tdx * ux + tdy * uy + tdz * uz;
  let px = tdx - along1 * ux;
  let py = tdy - along1 * uy;
  let pz = tdz - along1 * uz;
  const poleNorm = Math.sqrt(px * px + py * py + pz * pz);
  if (poleNorm < 1e-9) {
    // a straight leg bends forward: left x up = (-left z, 0, left x)
    const fx = -lz;
    const fz = lx;
    const f = fx * ux + fz * uz;
    px = fx - f * ux;
    py = -f * uy;
    pz = fz - f * uz;
  }
  const pn = Math.sqrt(px * px + py * py + pz * pz);
  if (pn > 0) {
    px /= pn;
    py /= pn;
    pz /= pn;
  }
  const along = dist > 0 ? (l1 * l1 - l2 * l2 + dist * dist) / (2 * dist) : 0;
  const a2 = l1 * l1 - along * along;
  const across = a2 > 0 ? Math.sqrt(a2) : 0;
  IK[0] = hx + along * ux + across * px;
  IK[1] = hy + along * uy + across * py;
  IK[2] = hz + along * uz + across * pz;
  IK[3] = hx + dist * ux;
  IK[4] = hy + dist * uy;
  IK[5] = hz + dist * uz;
}

/** (knee, ankle) keeping thigh and shin lengths: the ankle on a reachable target, else the leg fully
 * extended (or folded) towards it; the knee stays on its side of the hip->target axis. */
export function twoBoneIK(hip: Vec3, knee: Vec3, ankle: Vec3, target: Vec3, left: Vec3): [Vec3, Vec3] {
  twoBoneIKInto(...hip, ...knee, ...ankle, ...target, left[0], left[2]);
  return [[IK[0], IK[1], IK[2]], [IK[3], IK[4], IK[5]]];
}

/** (x, z) per frame, flat: metres to move each frame so the stance ankles stop sliding: each frame
 * moves back by the mean step of the ankles in contact at both of its ends, smoothed and summed. */
export function followOffsets(
  x: Float64Array, frames: number, config: CleanupConfig = DEFAULT_CLEANUP, given: Int8Array | null = null,
): Float64Array {
  const offsets = new Float64Array(frames * 2);
  if (frames < 2 || config.followShare === 0) return offsets;
  const slideX = new Float64Array(frames - 1);
  const slideZ = new Float64Array(frames - 1);
  const stance = new Float64Array(frames - 1);
  for (const [side, [, , ankle]] of LEGS.entries()) {
    const contact = detectContacts(x, frames, ankle, config, given, side);
    for (let t = 0, i = ankle * 3; t < frames - 1; t++, i += STRIDE) {
      if (!(contact[t] && contact[t + 1])) continue;
      slideX[t] += x[i + STRIDE] - x[i];
      slideZ[t] += x[i + STRIDE + 2] - x[i + 2];
      stance[t] += 1;
    }
  }
  for (let t = 0; t < frames - 1; t++) {
    const n = stance[t] > 1 ? stance[t] : 1;
    slideX[t] = -slideX[t] / n;
    slideZ[t] = -slideZ[t] / n;
  }
  const smoothX = windowMean(slideX, config.followWindow);
  const smoothZ = windowMean(slideZ, config.followWindow);
  for (let t = 1; t < frames; t++) {
    offsets[2 * t] = offsets[2 * t - 2] + config.followShare * smoothX[t - 1];
    offsets[2 * t + 1] = offsets[2 * t - 1] + config.followShare * smoothZ[t - 1];
  }
  return offsets;
}

/** The whole body moved in the floor plane by followOffsets: the pose is untouched, so the legs are
 * not stretched to hold a foot the body has travelled away from. */
export function followFeet(
  x: Float64Array, frames: number, config: CleanupConfig = DEFAULT_CLEANUP, given: Int8Array | null = null,
): Float64Array {
  const offsets = followOffsets(x, frames, config, given);
  const out = x.slice();
  for (let t = 0, o = 0; t < frames; t++, o += STRIDE) {
    const dx = offsets[2 * t];
    const dz = offsets[2 * t + 1];
    for (let i = o, end = o + STRIDE; i < end; i += 3) {
      out[i] += dx;
      out[i + 2] += dz;
    }
  }
  return out;
}

/** Each leg pulled by IK to its plant targets, the toe keeping its offset from the ankle;
 * contacts[side][t] says where the ankle was planted. */
export function plantFeet(
  x: Float64Array, frames: number, config: CleanupConfig = DEFAULT_CLEANUP, given: Int8Array | null = null,
): { joints: Float64Array; contacts: boolean[][] } {
  const out = x.slice();
  const contacts = LEGS.map(([hip, knee, ankle, toe], side) => {
    const contact = detectContacts(x, frames, ankle, config, given, side);
    if (contact.indexOf(1) < 0) return Array.from(contact, Boolean);
    const target = plantTargets(x, frames, ankle, contact, config);
    const [h, k, a, e] = [hip * 3, knee * 3, ankle * 3, toe * 3];
    const [lh, rh] = [HIPS[0] * 3, HIPS[1] * 3];
    for (let t = 0, o = 0; t < frames; t++, o += STRIDE) {
      const hx = x[o + h], hy = x[o + h + 1], hz = x[o + h + 2];
      const kx = x[o + k], ky = x[o + k + 1], kz = x[o + k + 2];
      const ax = x[o + a], ay = x[o + a + 1], az = x[o + a + 2];
      const tx = target[2 * t];
      const tz = target[2 * t + 1];
      const l1 = Math.sqrt((kx - hx) * (kx - hx) + (ky - hy) * (ky - hy) + (kz - hz) * (kz - hz));
      const l2 = Math.sqrt((ax - kx) * (ax - kx) + (ay - ky) * (ay - ky) + (az - kz) * (az - kz));
      const s = softScale(hx, hy, hz, ax, ay, az, tx, ay, tz, l1 + l2, config.softReachM);
      const gx = hx + (tx - hx) * s;
      const gy = hy + (ay - hy) * s;
      const gz = hz + (tz - hz) * s;
      twoBoneIKInto(hx, hy, hz, kx, ky, kz, ax, ay, az, gx, gy, gz, x[o + lh] - x[o + rh], x[o + lh + 2] - x[o + rh + 2]);
      out[o + k] = IK[0];
      out[o + k + 1] = IK[1];
      out[o + k + 2] = IK[2];
      out[o + a] = IK[3];
      out[o + a + 1] = IK[4];
      out[o + a + 2] = IK[5];
      out[o + e] = IK[3] + (x[o + e] - ax);
      out[o + e + 1] = IK[4] + (x[o + e + 1] - ay);
      out[o + e + 2] = IK[5] + (x[o + e + 2] - az);
    }
    return Array.from(contact, Boolean);
  });
  return { joints: out, contacts };
}

// ---------------------------------------------------------------- the whole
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
