/**
 * Synthetic motions for the render and export tests: forward kinematics of known
 * rotations on an SMPL-like skeleton whose bone lengths differ from the rest pose's,
 * the situation the solver faces with generated motion.
 */
import { Euler, Quaternion, Vector3 } from 'three';
import type { MotionSpec } from '../../../../web/src/render/motionSpec';

export const SMPL_NAMES = [
  'pelvis', 'l_hip', 'r_hip', 'spine1', 'l_knee', 'r_knee', 'spine2', 'l_ankle', 'r_ankle',
  'spine3', 'l_foot', 'r_foot', 'neck', 'l_collar', 'r_collar', 'head', 'l_shoulder',
  'r_shoulder', 'l_elbow', 'r_elbow', 'l_wrist', 'r_wrist',
];
export const SMPL_PARENTS = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19];
export const FPS = 20;

/** Offsets of the left side and the spine (metres, T-pose, facing +Z, left = +X); right mirrors left. */
const LEFT_AND_SPINE: Record<number, [number, number, number]> = {
  1: [0.06, -0.09, 0.0], 3: [0.0, 0.11, -0.01], 4: [0.01, -0.38, 0.005], 6: [0.0, 0.13, 0.01],
  7: [-0.01, -0.4, -0.04], 9: [0.0, 0.05, 0.0], 10: [0.02, -0.05, 0.12], 12: [0.0, 0.21, -0.03],
  13: [0.08, 0.12, -0.01], 15: [0.0, 0.09, 0.05], 16: [0.11, 0.03, -0.01], 18: [0.26, 0.0, 0.0],
  20: [0.25, 0.0, 0.0],
};
const MIRROR: Record<number, number> = { 2: 1, 5: 4, 8: 7, 11: 10, 14: 13, 17: 16, 19: 18, 21: 20 };

function tPoseOffsets(): number[][] {
  return SMPL_NAMES.map((_, j) => {
    if (j === 0) return [0, 0.93, 0];
    if (j in MIRROR) {
      const [x, y, z] = LEFT_AND_SPINE[MIRROR[j]];
      return [-x, y, z];
    }
    return [...LEFT_AND_SPINE[j]];
  });
}

function positionsFromOffsets(offsets: number[][]): number[][] {
  const out: number[][] = [];
  offsets.forEach((o, j) => {
    const p = SMPL_PARENTS[j];
    out.push(p === -1 ? [...o] : [out[p][0] + o[0], out[p][1] + o[1], out[p][2] + o[2]]);
  });
  return out;
}

/** A T-pose spec like the manifest's (arms along +-X, facing +Z). */
export function tPoseSpec(): MotionSpec {
  return { jointNames: SMPL_NAMES, parents: SMPL_PARENTS, restPose: positionsFromOffsets(tPoseOffsets()), fps: FPS };
}

/** HumanML3D's raw offset directions (arms hanging down): the solver must not assume a T-pose. */
export function armsDownSpec(): MotionSpec {
  const dirs = [
    [0, 0, 0], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, -1, 0], [0, 1, 0], [0, -1, 0],
    [0, -1, 0], [0, 1, 0], [0, 0, 1], [0, 0, 1], [0, 1, 0], [1, 0, 0], [-1, 0, 0], [0, 0, 1],
    [0, -1, 0], [0, -1, 0], [0, -1, 0], [0, -1, 0], [0, -1, 0], [0, -1, 0],
  ];
  const lengths = tPoseOffsets().map((o) => Math.hypot(o[0], o[1], o[2]));
  const offsets = dirs.map((d, j) => (j === 0 ? [0, 0.93, 0] : d.map((v) => v * lengths[j])));
  return { jointNames: SMPL_NAMES, parents: SMPL_PARENTS, restPose: positionsFromOffsets(offsets), fps: FPS };
}

/** Deterministic uniform numbers in [0, 1) (mulberry32), so failures reproduce. */
export function seededRandom(seed: number): () => number {
  let state = seed >>> 0;
  return () => {
    state = (state + 0x6d2b79f5) >>> 0;
    let z = state;
    z = Math.imul(z ^ (z >>> 15), z | 1);
    z ^= z + Math.imul(z ^ (z >>> 7), z | 61);
    return ((z ^ (z >>> 14)) >>> 0) / 4294967296;
  };
}

/** Bone length factors in [0.85, 1.15]: the generated body is not the rest pose's body. */
export function boneScales(seed: number): number[] {
  const random = seededRandom(seed);
  return SMPL_NAMES.map(() => 0.85 + 0.3 * random());
}

/** Per frame: root position and local rotation per joint. */
export interface PoseTrack {
  root: Vector3[];
  rotations: Quaternion[][];
}

/** FK of `track` on the T-pose offsets scaled by `scales`: (frames, 22, 3) flat. */
export function jointsFromTrack(track: PoseTrack, scales: number[]): Float32Array {
  const offsets = tPoseOffsets().map((o, j) => new Vector3(...o).multiplyScalar(scales[j]));
  const frames = track.root.length;
  const out = new Float32Array(frames * 22 * 3);
  const world: Quaternion[] = SMPL_NAMES.map(() => new Quaternion());
  const positions: Vector3[] = SMPL_NAMES.map(() => new Vector3());
  for (let f = 0; f < frames; f++) {
    for (let j = 0; j < 22; j++) {
      const p = SMPL_PARENTS[j];
      if (p === -1) {
        positions[j].copy(track.root[f]);
        world[j].copy(track.rotations[f][j]);
      } else {
        positions[j].copy(offsets[j]).applyQuaternion(world[p]).add(positions[p]);
        world[j].multiplyQuaternions(world[p], track.rotations[f][j]);
      }
      positions[j].toArray(out, (f * 22 + j) * 3);
    }
  }
  return out;
}

const euler = (x: number, y: number, z: number) => new Quaternion().setFromEuler(new Euler(x, y, z, 'XYZ'));

/** A walk: forward along +Z, turning slowly, legs and arms swinging, knees and elbows bending. */
export function walkTrack(frames: number): PoseTrack {
  const root: Vector3[] = [];
  const rotations: Quaternion[][] = [];
  for (let f = 0; f < frames; f++) {
    const t = f / FPS;
    const phase = 2 * Math.PI * 0.9 * t; // 0.9 strides per second
    const heading = 0.25 * t; // rad, a gentle left turn
    root.push(new Vector3(0.6 * Math.sin(heading) * t, 0.9 + 0.02 * Math.cos(2 * phase), 1.2 * t));
    const swing = 0.45 * Math.sin(phase);
    const q = SMPL_NAMES.map(() => new Quaternion());
    q[0] = euler(0.05, heading + 0.1 * Math.sin(phase), 0.04 * Math.sin(phase));
    q[1] = euler(-swing, 0.05, 0.03);
    q[2] = euler(swing, -0.05, -0.03);
    q[4] = euler(0.6 * Math.max(0, Math.sin(phase + 1.2)) + 0.1, 0, 0);
    q[5] = euler(0.6 * Math.max(0, Math.sin(phase + 1.2 + Math.PI)) + 0.1, 0, 0);
    q[7] = euler(-0.2 * Math.sin(phase), 0, 0);
    q[8] = euler(0.2 * Math.sin(phase), 0, 0);
    q[3] = euler(0.05, -0.08 * Math.sin(phase), 0);
    q[6] = euler(0.03, -0.05 * Math.sin(phase), 0);
    q[9] = euler(0.02, -0.05 * Math.sin(phase), 0);
    q[12] = euler(-0.1, 0.1 * Math.sin(phase), 0);
    q[15] = euler(0.15, 0, 0);
    q[13] = euler(0, 0, -0.1);
    q[14] = euler(0, 0, 0.1);
    q[16] = euler(swing, 0, -1.25); // arms down from the T-pose, swinging
    q[17] = euler(-swing, 0, 1.25);
    q[18] = euler(0, -0.3 - 0.2 * Math.sin(phase), 0);
    q[19] = euler(0, 0.3 - 0.2 * Math.sin(phase), 0);
    q[20] = euler(0, 0, 0.1);
    q[21] = euler(0, 0, -0.1);
    rotations.push(q);
  }
  return { root, rotations };
}

/** Independent random poses: every joint a uniformly random rotation, the root anywhere nearby. */
export function randomTrack(frames: number, seed: number): PoseTrack {
  const random = seededRandom(seed);
  const randomQuaternion = () => {
    // Shoemake's uniform quaternion from three uniforms.
    const [u1, u2, u3] = [random(), random(), random()];
    const a = Math.sqrt(1 - u1);
    const b = Math.sqrt(u1);
    return new Quaternion(a * Math.sin(2 * Math.PI * u2), a * Math.cos(2 * Math.PI * u2),
      b * Math.sin(2 * Math.PI * u3), b * Math.cos(2 * Math.PI * u3));
  };
  const root: Vector3[] = [];
  const rotations: Quaternion[][] = [];
  for (let f = 0; f < frames; f++) {
    root.push(new Vector3(4 * random() - 2, 0.5 + random(), 4 * random() - 2));
    rotations.push(SMPL_NAMES.map(() => randomQuaternion()));
  }
  return { root, rotations };
}

/** Adds uniform noise of +-amplitude metres to every coordinate: generated bones stretch per frame. */
export function jitter(joints: Float32Array, amplitude: number, seed: number): Float32Array {
  const random = seededRandom(seed);
  return joints.map((v) => v + amplitude * (2 * random() - 1));
}

/** Largest distance (metres) between corresponding joints of two flat (frames, J, 3) arrays. */
export function maxJointError(a: ArrayLike<number>, b: ArrayLike<number>): number {
  if (a.length !== b.length) throw new Error(`length mismatch ${a.length} vs ${b.length}`);
  let worst = 0;
  for (let i = 0; i < a.length; i += 3) {
    worst = Math.max(worst, Math.hypot(a[i] - b[i], a[i + 1] - b[i + 1], a[i + 2] - b[i + 2]));
  }
  return worst;
}
