/** Step 4b of the clean-up (python/mlct/inference/cleanup.py "4. contacts and planting"): the
 * body moved back by the stance feet's slide, then the ankles planted by two-bone leg IK. */
import { contactRuns, detectContacts } from './contacts';
import { type CleanupConfig, DEFAULT_CLEANUP, HIPS, LEGS, STRIDE, type Vec3, windowMean } from './shared';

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
