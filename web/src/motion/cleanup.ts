/**
 * Contact-aware clean-up of generated joints: the TypeScript twin of python/mlct/cleanup.py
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

/** The same numbers as CleanupConfig() in python/mlct/cleanup.py (the vectors check it). */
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

type Vec3 = [number, number, number];

function get(a: Float64Array, t: number, j: number): Vec3 {
  const i = t * STRIDE + j * 3;
  return [a[i], a[i + 1], a[i + 2]];
}

function set(a: Float64Array, t: number, j: number, v: Vec3): void {
  const i = t * STRIDE + j * 3;
  a[i] = v[0];
  a[i + 1] = v[1];
  a[i + 2] = v[2];
}

const sub = (a: Vec3, b: Vec3): Vec3 => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const add = (a: Vec3, b: Vec3): Vec3 => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
const scale = (a: Vec3, s: number): Vec3 => [a[0] * s, a[1] * s, a[2] * s];
const dot = (a: Vec3, b: Vec3): number => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const norm = (a: Vec3): number => Math.sqrt(dot(a, a));
const cross = (a: Vec3, b: Vec3): Vec3 => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];

function unit(v: Vec3): [Vec3, number] {
  const n = norm(v);
  return [n > 0 ? scale(v, 1 / n) : [0, 0, 0], n];
}

/** numpy's median: the middle value, or the mean of the two middle values. */
function median(values: Float64Array): number {
  const s = values.slice().sort();
  const m = s.length >> 1;
  return s.length % 2 ? s[m] : (s[m - 1] + s[m]) / 2;
}

/** numpy's default (linear) percentile. */
function percentile(values: number[], q: number): number {
  const s = [...values].sort((a, b) => a - b);
  const pos = (q / 100) * (s.length - 1);
  const lo = Math.floor(pos);
  const hi = Math.min(lo + 1, s.length - 1);
  return s[lo] + (pos - lo) * (s[hi] - s[lo]);
}

// ---------------------------------------------------------------- 1. jitter
/** Savitzky-Golay (cubic) over frames: cubic motion passes unchanged, ends included; motions
 * shorter than the window: a copy. */
export function savgol(x: Float64Array, frames: number, rows: readonly (readonly number[])[] = SAVGOL): Float64Array {
  const width = rows[0].length;
  const half = rows.length - 1;
  if (frames < width) return x.slice();
  const out = new Float64Array(x.length);
  // frame t of the output from `row` over the window that starts at frame `first`, going `step`
  const fit = (t: number, row: readonly number[], first: number, step: number): void => {
    const o = t * STRIDE;
    for (let i = 0; i < STRIDE; i++) {
      let sum = 0;
      for (let k = 0, f = first * STRIDE + i; k < width; k++, f += step * STRIDE) sum += row[k] * x[f];
      out[o + i] = sum;
    }
  };
  for (let t = half; t < frames - half; t++) fit(t, rows[half], t - half, 1);
  for (let row = 0; row < half; row++) {
    fit(row, rows[row], 0, 1);
    fit(frames - 1 - row, rows[row], frames - 1, -1);
  }
  return out;
}

export function removeJitter(x: Float64Array, frames: number, config: CleanupConfig = DEFAULT_CLEANUP): Float64Array {
  const smooth = savgol(x, frames);
  const out = new Float64Array(x.length);
  for (let j = 0; j < NUM_JOINTS; j++) {
    let energy = 0;
    for (let t = 0; t < frames; t++) {
      for (let c = 0; c < 3; c++) {
        const i = t * STRIDE + j * 3 + c;
        energy += (x[i] - smooth[i]) ** 2;
      }
    }
    const rms = Math.sqrt(energy / (frames * 3));
    const reference = config.jitterRmsM[j];
    const keep = rms > reference ? reference / rms : 1;
    for (let t = 0; t < frames; t++) {
      for (let c = 0; c < 3; c++) {
        const i = t * STRIDE + j * 3 + c;
        out[i] = smooth[i] + keep * (x[i] - smooth[i]);
      }
    }
  }
  return out;
}

// ---------------------------------------------------------------- 2. fitted skeleton
function boneLength(x: Float64Array, t: number, j: number): number {
  const a = t * STRIDE + j * 3;
  const b = t * STRIDE + PARENTS[j] * 3;
  const dx = x[a] - x[b];
  const dy = x[a + 1] - x[b + 1];
  const dz = x[a + 2] - x[b + 2];
  return Math.sqrt(dx * dx + dy * dy + dz * dz);
}

/** Median length of each joint's bone over the motion (root: 0). */
export function boneLengths(x: Float64Array, frames: number): Float64Array {
  const lengths = new Float64Array(NUM_JOINTS);
  const values = new Float64Array(frames);
  for (let j = 1; j < NUM_JOINTS; j++) {
    for (let t = 0; t < frames; t++) values[t] = boneLength(x, t, j);
    lengths[j] = median(values);
  }
  return lengths;
}

/** Each joint re-placed at its bone's length along its parent->joint direction, parents first;
 * a bone of zero length keeps its joint on the parent. */
export function imposeLengths(x: Float64Array, frames: number, lengths: Float64Array): Float64Array {
  const out = x.slice();
  for (let t = 0; t < frames; t++) {
    for (let j = 1; j < NUM_JOINTS; j++) {
      const a = t * STRIDE + j * 3;
      const b = t * STRIDE + PARENTS[j] * 3;
      const n = boneLength(x, t, j);
      for (let c = 0; c < 3; c++) out[a + c] = out[b + c] + lengths[j] * (n > 0 ? (x[a + c] - x[b + c]) / n : 0);
    }
  }
  return out;
}

// ---------------------------------------------------------------- 3. lift
function windowMax(x: Float64Array, w: number): Float64Array {
  const out = new Float64Array(x.length);
  for (let i = 0; i < x.length; i++) {
    let m = -Infinity;
    for (let k = Math.max(0, i - w); k < Math.min(x.length, i + w + 1); k++) m = Math.max(m, x[k]);
    out[i] = m;
  }
  return out;
}

/** numpy's mean of each window: a sum in order, then one division. */
function windowMean(x: Float64Array, w: number): Float64Array {
  const out = new Float64Array(x.length);
  for (let i = 0; i < x.length; i++) {
    const lo = Math.max(0, i - w);
    const hi = Math.min(x.length, i + w + 1);
    let sum = 0;
    for (let k = lo; k < hi; k++) sum += x[k];
    out[i] = sum / (hi - lo);
  }
  return out;
}

/** Metres to raise each frame: a box average of a running max of the needed lift (no steps). */
export function floorLift(x: Float64Array, frames: number, config: CleanupConfig = DEFAULT_CLEANUP): Float64Array {
  const need = new Float64Array(frames);
  let any = false;
  for (let t = 0; t < frames; t++) {
    let lowest = Infinity;
    for (let j = 0; j < NUM_JOINTS; j++) lowest = Math.min(lowest, x[t * STRIDE + j * 3 + 1]);
    need[t] = Math.max(-lowest, 0);
    any ||= need[t] > 0;
  }
  if (!any) return need;
  return windowMean(windowMax(need, config.liftWindow), config.liftWindow);
}

export function lift(x: Float64Array, frames: number, config: CleanupConfig = DEFAULT_CLEANUP): Float64Array {
  const up = floorLift(x, frames, config);
  const out = x.slice();
  // after the lift only rounding (y + -y = -1e-17) leaves a joint below the floor: set it on it
  for (let t = 0; t < frames; t++) {
    for (let j = 0; j < NUM_JOINTS; j++) {
      const i = t * STRIDE + j * 3 + 1;
      out[i] = Math.max(x[i] + up[t], 0);
    }
  }
  return out;
}

// ---------------------------------------------------------------- 4. contacts and planting
/** m/s of a track in the floor plane: central differences, one-sided at the ends. */
export function horizontalSpeed(track: Vec3[], fps: number): number[] {
  const n = track.length;
  if (n < 2) return new Array<number>(n).fill(0);
  return track.map((_, t) => {
    const a = track[Math.max(t - 1, 0)];
    const b = track[Math.min(t + 1, n - 1)];
    const span = t === 0 || t === n - 1 ? 1 : 2;
    return Math.sqrt(((b[0] - a[0]) / span) ** 2 + ((b[2] - a[2]) / span) ** 2) * fps;
  });
}

export function stanceHeight(heights: number[], config: CleanupConfig = DEFAULT_CLEANUP): number {
  return Math.min(percentile(heights, config.stancePercentile), config.stanceMaxM);
}

/** [start, end) of every run of true. */
export function contactRuns(contact: boolean[]): [number, number][] {
  const runs: [number, number][] = [];
  let start = -1;
  contact.forEach((on, t) => {
    if (on && start < 0) start = t;
    if (!on && start >= 0) {
      runs.push([start, t]);
      start = -1;
    }
  });
  if (start >= 0) runs.push([start, contact.length]);
  return runs;
}

/** Whether the ankle is in contact: height above the floor and the foot's stance decides (a
 * sliding foot is fast), with hysteresis, a loose speed bound and a minimum length. */
export function detectContacts(ankle: Vec3[], config: CleanupConfig = DEFAULT_CLEANUP): boolean[] {
  const stance = stanceHeight(ankle.map((a) => a[1]), config);
  const speed = horizontalSpeed(ankle, config.fps);
  let on = false;
  const contact = ankle.map((a, t) => {
    const height = a[1] - stance;
    on = on
      ? height <= config.exitHeightM && speed[t] <= config.exitSpeedMS
      : height <= config.enterHeightM && speed[t] <= config.enterSpeedMS;
    return on;
  });
  for (const [start, end] of contactRuns(contact)) {
    if (end - start < config.minContactFrames) contact.fill(false, start, end);
  }
  return contact;
}

const smoothstep = (x: number): number => {
  const c = Math.min(Math.max(x, 0), 1);
  return c * c * (3 - 2 * c);
};

/** Where the ankle should be: in the floor plane its position at a contact's start during the
 * contact, blended in and out over blendFrames; its height stays the original's. */
export function plantTargets(ankle: Vec3[], contact: boolean[], config: CleanupConfig = DEFAULT_CLEANUP): Vec3[] {
  const locks = contactRuns(contact).map(([start, end]) => ({ start, end, lock: ankle[start] }));
  return ankle.map((a, t) => {
    let bestW = 0;
    let best: Vec3 | null = null;
    for (const { start, end, lock } of locks) {
      const d = t < start ? start - t : t >= end ? t - (end - 1) : 0;
      const w = d > 0 ? smoothstep(1 - d / (config.blendFrames + 1)) : 1;
      if (w > bestW) {
        bestW = w; // the nearest contact wins; on a tie the earlier one
        best = lock;
      }
    }
    if (best === null) return [a[0], a[1], a[2]];
    return [a[0] + bestW * (best[0] - a[0]), a[1], a[2] + bestW * (best[2] - a[2])];
  });
}

/** The target pulled towards the hip so the leg nears full extension exponentially over its last
 * `soft` metres (soft IK) instead of snapping straight; reach beyond the original pose's only. */
export function softReach(hip: Vec3, ankle: Vec3, target: Vec3, reach: number, soft: number): Vec3 {
  const offset = sub(target, hip);
  const dist = norm(offset);
  const start = Math.min(Math.max(reach - soft, norm(sub(ankle, hip))), reach);
  const span = reach - start;
  if (dist <= start || span <= 0) return target;
  return add(hip, scale(offset, (start + span * (1 - Math.exp(-(dist - start) / span))) / dist));
}

/** (knee, ankle) keeping thigh and shin lengths: the ankle on a reachable target, else the leg fully
 * extended (or folded) towards it; the knee stays on its side of the hip->target axis. */
export function twoBoneIK(hip: Vec3, knee: Vec3, ankle: Vec3, target: Vec3, left: Vec3): [Vec3, Vec3] {
  const l1 = norm(sub(knee, hip));
  const l2 = norm(sub(ankle, knee));
  let [axis, dist] = unit(sub(target, hip));
  if (dist === 0) [axis] = unit(sub(ankle, hip));
  dist = Math.min(Math.max(dist, Math.abs(l1 - l2)), l1 + l2);
  const thigh = sub(knee, hip);
  let [pole, poleNorm] = unit(sub(thigh, scale(axis, dot(thigh, axis))));
  if (poleNorm < 1e-9) {
    const forward = cross(left, [0, 1, 0]);
    [pole] = unit(sub(forward, scale(axis, dot(forward, axis))));
  }
  const along = dist > 0 ? (l1 * l1 - l2 * l2 + dist * dist) / (2 * dist) : 0;
  const across = Math.sqrt(Math.max(l1 * l1 - along * along, 0));
  return [add(add(hip, scale(axis, along)), scale(pole, across)), add(hip, scale(axis, dist))];
}

/** Metres (x, z) to move each frame so the stance ankles stop sliding: each frame moves back by the
 * mean step of the ankles in contact at both of its ends, smoothed and summed over time. */
export function followOffsets(x: Float64Array, frames: number, config: CleanupConfig = DEFAULT_CLEANUP): Vec3[] {
  const offsets: Vec3[] = Array.from({ length: frames }, () => [0, 0, 0]);
  if (frames < 2 || config.followShare === 0) return offsets;
  const slideX = new Float64Array(frames - 1);
  const slideZ = new Float64Array(frames - 1);
  const stance = new Float64Array(frames - 1);
  for (const [, , ankle] of LEGS) {
    const track = Array.from({ length: frames }, (_, t) => get(x, t, ankle));
    const contact = detectContacts(track, config);
    for (let t = 0; t < frames - 1; t++) {
      if (!(contact[t] && contact[t + 1])) continue;
      slideX[t] += track[t + 1][0] - track[t][0];
      slideZ[t] += track[t + 1][2] - track[t][2];
      stance[t] += 1;
    }
  }
  const stepX = slideX.map((v, t) => -v / Math.max(stance[t], 1));
  const stepZ = slideZ.map((v, t) => -v / Math.max(stance[t], 1));
  const smoothX = windowMean(stepX, config.followWindow);
  const smoothZ = windowMean(stepZ, config.followWindow);
  for (let t = 1; t < frames; t++) {
    const prev = offsets[t - 1];
    offsets[t] = [prev[0] + config.followShare * smoothX[t - 1], 0, prev[2] + config.followShare * smoothZ[t - 1]];
  }
  return offsets;
}

/** The whole body moved in the floor plane by followOffsets: the pose is untouched, so the legs are
 * not stretched to hold a foot the body has travelled away from. */
export function followFeet(x: Float64Array, frames: number, config: CleanupConfig = DEFAULT_CLEANUP): Float64Array {
  const offsets = followOffsets(x, frames, config);
  const out = x.slice();
  for (let t = 0; t < frames; t++) {
    for (let j = 0; j < NUM_JOINTS; j++) {
      out[t * STRIDE + j * 3] += offsets[t][0];
      out[t * STRIDE + j * 3 + 2] += offsets[t][2];
    }
  }
  return out;
}

/** Each leg pulled by IK to its plant targets, the toe keeping its offset from the ankle;
 * contacts[side][t] says where the ankle was planted. */
export function plantFeet(
  x: Float64Array, frames: number, config: CleanupConfig = DEFAULT_CLEANUP,
): { joints: Float64Array; contacts: boolean[][] } {
  const out = x.slice();
  const contacts = LEGS.map(([hip, knee, ankle, toe]) => {
    const track = Array.from({ length: frames }, (_, t) => get(x, t, ankle));
    const contact = detectContacts(track, config);
    if (!contact.some(Boolean)) return contact;
    const target = plantTargets(track, contact, config);
    for (let t = 0; t < frames; t++) {
      const h = get(x, t, hip);
      const k0 = get(x, t, knee);
      const a0 = track[t];
      const reach = norm(sub(k0, h)) + norm(sub(a0, k0));
      const goal = softReach(h, a0, target[t], reach, config.softReachM);
      const left = sub(get(x, t, HIPS[0]), get(x, t, HIPS[1]));
      const [k, a] = twoBoneIK(h, k0, a0, goal, left);
      set(out, t, knee, k);
      set(out, t, ankle, a);
      set(out, t, toe, add(a, sub(get(x, t, toe), a0)));
    }
    return contact;
  });
  return { joints: out, contacts };
}

// ---------------------------------------------------------------- the whole
export function checkJoints(joints: ArrayLike<number>, frames: number): void {
  if (!Number.isInteger(frames) || frames < 1 || joints.length !== frames * STRIDE) {
    throw new Error(`clean-up wants ${frames} frames x ${NUM_JOINTS} joints x 3 values, got ${joints.length} values`);
  }
  for (let i = 0; i < joints.length; i++) {
    if (!Number.isFinite(joints[i])) throw new Error('clean-up: the joints hold NaN or infinite values');
  }
}

/** The clean-up of docs/CLEANUP.md: (frames * 22 * 3) joints in, a new float64 array out. */
export function cleanupMotion(
  joints: ArrayLike<number>, frames: number, config: CleanupConfig = DEFAULT_CLEANUP,
): Float64Array {
  checkJoints(joints, frames);
  const smooth = removeJitter(Float64Array.from(joints), frames, config);
  const lengths = boneLengths(smooth, frames);
  const lifted = lift(imposeLengths(smooth, frames, lengths), frames, config);
  const { joints: planted } = plantFeet(followFeet(lifted, frames, config), frames, config);
  return lift(imposeLengths(planted, frames, lengths), frames, config);
}
