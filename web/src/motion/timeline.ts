/**
 * A timeline of prompts joined into one motion: the TypeScript twin of
 * python/mlct/inference/timeline.py (docs/TIMELINE.md). Joints are flat (T * 22 * 3) metres,
 * Y up, float64; tests/vectors/timeline.json holds both languages to 1e-6 m.
 * Each segment but the last is generated a transition window longer than asked; the next one is
 * turned about Y and moved in x/z so it starts facing and standing where the window starts, then
 * the two overlap: root-relative poses and root height crossfade with a smoothstep and the root's
 * x/z follows the crossfaded velocity, so the path bends without a bump. The clean-up after it is
 * told the feet's contacts inside each window (windowContacts): planted where either segment, on its
 * own, has the foot in contact.
 */
import { DEFAULT_CLEANUP, detectContacts, LEGS, type CleanupConfig } from './cleanup';

export const TIMELINE_FPS = 20;
export const MAX_TOTAL_S = 60;
export const SEGMENT_SECONDS = { min: 1, max: 9.8 } as const;
export const TRANSITION_S = 0.75;
const J = 22;
const STRIDE = J * 3;
const [L_HIP, R_HIP, L_SHOULDER, R_SHOULDER] = [1, 2, 16, 17];

export interface MotionPart {
  readonly joints: ArrayLike<number>;
  readonly frames: number;
}

export function transitionFrames(fps = TIMELINE_FPS, seconds = TRANSITION_S): number {
  return Math.round(seconds * fps);
}

/** Seconds to generate per segment: all but the last carry the window too, capped at the longest motion. */
export function generationSeconds(seconds: readonly number[], fps = TIMELINE_FPS): number[] {
  const extra = transitionFrames(fps) / fps;
  return seconds.map((s, k) => (k === seconds.length - 1 ? s : Math.min(s + extra, SEGMENT_SECONDS.max)));
}

/** Why these segment lengths cannot make a timeline, or null. */
export function timelineProblem(seconds: readonly number[]): string | null {
  if (seconds.length === 0) return 'The timeline has no segments: add one.';
  const bad = seconds.findIndex((s) => !(s >= SEGMENT_SECONDS.min && s <= SEGMENT_SECONDS.max));
  if (bad >= 0) return `Segment ${bad + 1} lasts ${seconds[bad]} s; each segment must last ${SEGMENT_SECONDS.min} to ${SEGMENT_SECONDS.max} s.`;
  const total = seconds.reduce((a, b) => a + b, 0);
  if (total > MAX_TOTAL_S + 1e-9) return `The timeline lasts ${total.toFixed(1)} s; at most ${MAX_TOTAL_S} s: shorten or remove a segment.`;
  return null;
}

function smoothstep(x: number): number {
  const c = Math.min(1, Math.max(0, x));
  return c * c * (3 - 2 * c);
}

/** Facing angle about Y (atan2(x, z) of the forward vector) of frame f. */
export function heading(x: ArrayLike<number>, f: number): number {
  const at = (j: number, k: number) => x[f * STRIDE + j * 3 + k] as number;
  const ax = at(R_HIP, 0) - at(L_HIP, 0) + at(R_SHOULDER, 0) - at(L_SHOULDER, 0);
  const az = at(R_HIP, 2) - at(L_HIP, 2) + at(R_SHOULDER, 2) - at(L_SHOULDER, 2);
  // forward = up x across = (az, 0, -ax), as HumanML3D faces its motions
  return Math.atan2(az, -ax);
}

/** The segment turned and moved so its first frame faces and stands (x/z) as frame f of `anchor`. */
function align(part: MotionPart, anchor: Float64Array, f: number): Float64Array {
  const src = part.joints;
  const angle = heading(anchor, f) - heading(src, 0);
  const c = Math.cos(angle);
  const s = Math.sin(angle);
  const [rx, rz] = [src[0] as number, src[2] as number];
  const [ax, az] = [anchor[f * STRIDE] as number, anchor[f * STRIDE + 2] as number];
  const out = new Float64Array(part.frames * STRIDE);
  for (let i = 0; i < out.length; i += 3) {
    const x = (src[i] as number) - rx;
    const z = (src[i + 2] as number) - rz;
    out[i] = c * x + s * z + ax;
    out[i + 1] = src[i + 1] as number;
    out[i + 2] = -s * x + c * z + az;
  }
  return out;
}

/** joined + part, overlapping on joined's last `window` frames; returns the new joined motion. */
function joinTwo(joined: Float64Array, frames: number, part: MotionPart, window: number): Float64Array {
  if (frames <= window || part.frames <= window) throw new Error(`a segment of ${Math.min(frames, part.frames)} frames cannot overlap ${window} frames`);
  const start = frames - window;
  const after = align(part, joined, start);
  const out = new Float64Array((start + part.frames) * STRIDE);
  out.set(joined.subarray(0, start * STRIDE));
  let px = joined[start * STRIDE] as number;
  let pz = joined[start * STRIDE + 2] as number;
  for (let t = 0; t < window; t++) {
    const w = smoothstep((t + 1) / (window + 1));
    const a = (start + t) * STRIDE;
    const b = t * STRIDE;
    if (t > 0) {
      px += (1 - w) * ((joined[a] as number) - (joined[a - STRIDE] as number)) + w * ((after[b] as number) - (after[b - STRIDE] as number));
      pz += (1 - w) * ((joined[a + 2] as number) - (joined[a + 2 - STRIDE] as number)) + w * ((after[b + 2] as number) - (after[b + 2 - STRIDE] as number));
    }
    const root = [px, (1 - w) * (joined[a + 1] as number) + w * (after[b + 1] as number), pz];
    for (let j = 0; j < J; j++) {
      for (let k = 0; k < 3; k++) {
        const rel = (1 - w) * ((joined[a + j * 3 + k] as number) - (joined[a + k] as number)) + w * ((after[b + j * 3 + k] as number) - (after[b + k] as number));
        out[a + j * 3 + k] = rel + (root[k] as number);
      }
    }
  }
  // The rest of the segment goes on from where the window's root ended.
  const dx = px - (after[(window - 1) * STRIDE] as number);
  const dz = pz - (after[(window - 1) * STRIDE + 2] as number);
  for (let t = window; t < part.frames; t++) {
    const o = (start + t) * STRIDE;
    const b = t * STRIDE;
    for (let i = 0; i < STRIDE; i += 3) {
      out[o + i] = (after[b + i] as number) + dx;
      out[o + i + 1] = after[b + i + 1] as number;
      out[o + i + 2] = (after[b + i + 2] as number) + dz;
    }
  }
  return out;
}

export interface JoinedMotion {
  readonly joints: Float64Array;
  readonly frames: number;
  /** Frame of the joined motion where each segment begins (its transition window's first frame). */
  readonly starts: number[];
  /** windowContacts of the segments: what the clean-up is told (cleanupMotion's `given`). */
  readonly contacts: Int8Array;
}

/** Per frame of the joined motion, left then right ankle: inside each transition window 1 where the
 * outgoing or the incoming segment has the foot in contact there (each segment's contacts detected
 * on it alone, as the clean-up detects them), widened by CONTACT_GROW_FRAMES, else 0; -1 outside the
 * windows (the clean-up detects those). */
export function windowContacts(
  parts: readonly MotionPart[], starts: readonly number[], window: number, config: CleanupConfig = DEFAULT_CLEANUP,
): Int8Array {
  const last = parts[parts.length - 1] as MotionPart;
  const total = (starts[starts.length - 1] as number) + last.frames;
  const given = new Int8Array(total * 2).fill(-1);
  if (window <= 0 || parts.length < 2) return given;
  const own = parts.map((p) => {
    const x = new Float64Array(p.joints);
    return LEGS.map(([, , ankle]) => detectContacts(x, p.frames, ankle, config));
  });
  for (let k = 1; k < parts.length; k++) {
    const start = starts[k] as number;
    const tail = start - (starts[k - 1] as number); // the window's first frame in the outgoing segment
    for (let side = 0; side < 2; side++) {
      const a = (own[k - 1] as Uint8Array[])[side] as Uint8Array;
      const b = (own[k] as Uint8Array[])[side] as Uint8Array;
      const told = new Uint8Array(window);
      for (let t = 0; t < window; t++) told[t] = (a[tail + t] as number) | (b[t] as number);
      const grown = growRuns(told, CONTACT_GROW_FRAMES);
      for (let t = 0; t < window; t++) given[2 * (start + t) + side] = grown[t] as number;
    }
  }
  return given;
}

/**
 * Frames by which every told contact run in a window is widened each side. The two segments' steps
 * do not line up in a window, so the frame before or after either one's contact is a foot landing
 * or lifting off, crossfaded low and fast: planting it a frame longer holds it. Measured on 27 joins
 * (bench/timeline.md's timelines) 21 met both 1.3x targets against 19 without, and on 17 fresh ones,
 * written before they were measured, 10 against 9 (docs/TIMELINE.md).
 */
export const CONTACT_GROW_FRAMES = 1;

/** `contact` (0/1 per frame) with every run widened by `frames` each side, within its length. */
function growRuns(contact: Uint8Array, frames: number): Uint8Array {
  const out = Uint8Array.from(contact);
  for (let t = 0; t < contact.length; t++) {
    if (!contact[t]) continue;
    for (let d = 1; d <= frames; d++) {
      if (t - d >= 0) out[t - d] = 1;
      if (t + d < contact.length) out[t + d] = 1;
    }
  }
  return out;
}

/** The segments joined into one motion; the first is kept as it is. */
export function joinSegments(parts: readonly MotionPart[], window: number): JoinedMotion {
  if (!Number.isInteger(window) || window < 1) throw new Error(`the transition window must be a whole number of frames >= 1, got ${window}`);
  const first = parts[0];
  if (!first) throw new Error('nothing to join: no segments');
  for (const p of parts) {
    if (p.joints.length !== p.frames * STRIDE) throw new Error(`a segment of ${p.frames} frames holds ${p.joints.length} values, not ${p.frames * STRIDE}`);
  }
  let joined: Float64Array = Float64Array.from(first.joints);
  let frames = first.frames;
  const starts = [0];
  for (const part of parts.slice(1)) {
    starts.push(frames - window);
    joined = joinTwo(joined, frames, part, window);
    frames = joined.length / STRIDE;
  }
  return { joints: joined, frames, starts, contacts: windowContacts(parts, starts, window) };
}
