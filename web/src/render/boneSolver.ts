/**
 * Bone solver: local bone rotations (and translations) from generated joint positions.
 *
 * Each joint j owns one bone whose local rotation aims its children:
 * - one child: the shortest-arc rotation from the rest direction to the target
 *   direction, both in the parent's frame (so the bone inherits the parent's twist);
 * - several children (pelvis, spine3): the best-fit rotation over all children
 *   (bestFitRotation), which also gives the root its heading from the hips;
 * - no children (head, wrists, toes): identity, as nothing in the joints constrains it.
 *
 * The generated motion's bone lengths differ from the rest pose's and vary a little
 * from frame to frame, and a best fit cannot aim every child exactly. So the solver
 * also returns each joint's local translation per frame: the target offset from the
 * parent expressed in the parent's solved frame. Forward kinematics of (rotations,
 * translations) then puts every joint exactly at its generated position.
 */
import { Quaternion, Vector3 } from 'three';
import { bestFitRotation } from './bestFitRotation';
import { restOffsets, type SkeletonTopology } from './motionSpec';

/** Below this length (metres) a bone direction is undefined and the bone keeps its rest rotation. */
const MIN_BONE_LENGTH_M = 1e-6;

/** Solved bones of a whole motion. Arrays are flat, frame-major, joint order of the spec. */
export interface SolvedMotion {
  readonly frames: number;
  readonly fps: number;
  readonly jointCount: number;
  /** (frames, J, 4) local quaternions x, y, z, w; hemisphere-continuous over time. */
  readonly rotations: Float32Array;
  /** (frames, J, 3) local translations in metres; the root's is its world position. */
  readonly translations: Float32Array;
}

/** Joint positions (frames, J, 3) flat, metres. */
export type JointArray = Float32Array | Float64Array;

/** Solves every frame of `joints` (frames * J * 3) against the skeleton's rest pose. */
export function solveMotion(
  skeleton: SkeletonTopology,
  joints: JointArray,
  frames: number,
  fps: number,
): SolvedMotion {
  return new MotionSolver(skeleton, joints, frames, fps).complete();
}

/**
 * solveMotion a frame at a time, in order, as far as asked: the viewer poses a new motion's
 * first frame without solving the rest (a 55 s timeline is 1100 frames, 33 ms in Chromium),
 * and solves the others as playback or an export reaches them. The frames solved so far are
 * the same numbers solveMotion gives (each frame's hemisphere follows the one before it).
 */
export class MotionSolver {
  /** Full-size arrays; frames at or after `solvedFrames` are zeros until solved. */
  readonly motion: SolvedMotion;
  private solvedFrames = 0;
  private readonly frame: FrameSolver;
  private readonly j3: number;

  constructor(
    private readonly skeleton: SkeletonTopology,
    private readonly joints: JointArray,
    frames: number,
    fps: number,
  ) {
    this.j3 = skeleton.jointCount * 3;
    if (!Number.isInteger(frames) || frames < 1) throw new Error(`solveMotion: frames must be >= 1, got ${frames}`);
    if (joints.length !== frames * this.j3) {
      throw new Error(`solveMotion: expected ${frames}*${skeleton.jointCount}*3 = ${frames * this.j3} values, got ${joints.length}`);
    }
    if (!(fps > 0)) throw new Error(`solveMotion: fps must be positive, got ${fps}`);
    this.frame = new FrameSolver(skeleton, restDirections(skeleton));
    this.motion = {
      frames,
      fps,
      jointCount: skeleton.jointCount,
      rotations: new Float32Array(frames * skeleton.jointCount * 4),
      translations: new Float32Array(frames * this.j3),
    };
  }

  /** Frames 0 .. frame (clamped to the motion) are solved when it returns. */
  solveTo(frame: number): SolvedMotion {
    const last = Math.min(Math.max(Math.floor(frame), 0), this.motion.frames - 1);
    const n = this.skeleton.jointCount;
    for (let f = this.solvedFrames; f <= last; f++) {
      this.frame.solve(this.joints, f * this.j3);
      this.frame.write(this.motion.rotations, this.motion.translations, f);
      if (f > 0) keepHemisphere(this.motion.rotations, f, n);
    }
    this.solvedFrames = Math.max(this.solvedFrames, last + 1);
    return this.motion;
  }

  complete(): SolvedMotion {
    return this.solveTo(this.motion.frames - 1);
  }
}

/** World joint positions (frames * J * 3) of solved bones: the inverse of solveMotion. */
export function forwardKinematics(skeleton: SkeletonTopology, solved: SolvedMotion): Float64Array {
  const count = skeleton.jointCount;
  const out = new Float64Array(solved.frames * count * 3);
  const world = Array.from({ length: count }, () => new Quaternion());
  const local = new Quaternion();
  const offset = new Vector3();
  for (let f = 0; f < solved.frames; f++) {
    for (const j of skeleton.order) {
      const p = skeleton.spec.parents[j];
      local.fromArray(solved.rotations, (f * count + j) * 4);
      offset.fromArray(solved.translations, (f * count + j) * 3);
      const base = (f * count + j) * 3;
      if (p === -1) {
        world[j].copy(local);
        out[base] = offset.x; out[base + 1] = offset.y; out[base + 2] = offset.z;
        continue;
      }
      // p_j = p_parent + W_parent t_j;  W_j = W_parent L_j
      offset.applyQuaternion(world[p]);
      const pb = (f * count + p) * 3;
      out[base] = out[pb] + offset.x; out[base + 1] = out[pb + 1] + offset.y; out[base + 2] = out[pb + 2] + offset.z;
      world[j].multiplyQuaternions(world[p], local);
    }
  }
  return out;
}

/** Per joint, the rest offsets of its children (in the rest frame, where rotations are identity). */
function restDirections(skeleton: SkeletonTopology): Vector3[][] {
  const offsets = restOffsets(skeleton);
  return skeleton.children.map((kids) => kids.map((c) => new Vector3().fromArray(offsets, c * 3)));
}

/** Scratch state for solving one frame; reused across frames to avoid allocation. */
class FrameSolver {
  private readonly world: Quaternion[];
  private readonly local: Quaternion[];
  private readonly translation: Vector3[];
  private readonly inverseParent = new Quaternion();
  private readonly targets: Vector3[][];
  private readonly sources: Vector3[][];

  constructor(
    private readonly skeleton: SkeletonTopology,
    private readonly rest: Vector3[][],
  ) {
    const n = skeleton.jointCount;
    this.world = Array.from({ length: n }, () => new Quaternion());
    this.local = Array.from({ length: n }, () => new Quaternion());
    this.translation = Array.from({ length: n }, () => new Vector3());
    this.targets = rest.map((kids) => kids.map(() => new Vector3()));
    this.sources = rest.map((kids) => kids.map(() => new Vector3()));
  }

  /** Solves the frame whose joints start at `base` in `joints`. */
  solve(joints: JointArray, base: number): void {
    const { parents } = this.skeleton.spec;
    for (const j of this.skeleton.order) {
      const p = parents[j];
      // 1. Translation: the target offset from the parent, in the parent's solved frame.
      const t = this.translation[j].set(joints[base + j * 3], joints[base + j * 3 + 1], joints[base + j * 3 + 2]);
      if (p === -1) {
        this.inverseParent.identity();
      } else {
        t.x -= joints[base + p * 3]; t.y -= joints[base + p * 3 + 1]; t.z -= joints[base + p * 3 + 2];
        this.inverseParent.copy(this.world[p]).invert();
        t.applyQuaternion(this.inverseParent);
      }
      // 2. Rotation: aim the children (directions taken into the parent's frame).
      this.solveLocalRotation(j, joints, base);
      if (p === -1) this.world[j].copy(this.local[j]);
      else this.world[j].multiplyQuaternions(this.world[p], this.local[j]);
    }
  }

  write(rotations: Float32Array, translations: Float32Array, f: number): void {
    const n = this.skeleton.jointCount;
    for (let j = 0; j < n; j++) {
      this.local[j].toArray(rotations, (f * n + j) * 4);
      this.translation[j].toArray(translations, (f * n + j) * 3);
    }
  }

  /** Local rotation of joint j's bone; `inverseParent` holds the inverse of the parent's world rotation. */
  private solveLocalRotation(j: number, joints: JointArray, base: number): void {
    const kids = this.skeleton.children[j];
    const sources = this.sources[j];
    const targets = this.targets[j];
    let used = 0;
    for (let i = 0; i < kids.length; i++) {
      const c = kids[i];
      const target = targets[used].set(
        joints[base + c * 3] - joints[base + j * 3],
        joints[base + c * 3 + 1] - joints[base + j * 3 + 1],
        joints[base + c * 3 + 2] - joints[base + j * 3 + 2],
      );
      const rest = this.rest[j][i];
      if (target.length() < MIN_BONE_LENGTH_M || rest.length() < MIN_BONE_LENGTH_M) continue;
      // Unit directions: each child counts the same whatever its length.
      target.applyQuaternion(this.inverseParent).normalize();
      sources[used].copy(rest).normalize();
      used++;
    }
    const local = this.local[j];
    if (used === 0) local.identity();
    else if (used === 1) local.setFromUnitVectors(sources[0], targets[0]);
    else bestFitRotation(sources.slice(0, used), targets.slice(0, used), local);
  }
}

/** Flips frame f's quaternions into the hemisphere of frame f - 1's (q and -q are one rotation). */
function keepHemisphere(rotations: Float32Array, f: number, jointCount: number): void {
  for (let j = 0; j < jointCount; j++) {
    const a = ((f - 1) * jointCount + j) * 4;
    const b = (f * jointCount + j) * 4;
    const dot = rotations[a] * rotations[b] + rotations[a + 1] * rotations[b + 1]
      + rotations[a + 2] * rotations[b + 2] + rotations[a + 3] * rotations[b + 3];
    if (dot < 0) for (let k = 0; k < 4; k++) rotations[b + k] = -rotations[b + k];
  }
}
